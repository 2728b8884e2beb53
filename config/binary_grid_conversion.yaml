# BinaryGridConversionNodelet parameters (private namespace). Defaults as in the code.
encoding: ternary           # 'ternary': 100 occupied / 0 free / -1 unknown (slam_gmapping); 'paper': 100 / -1
occupied_probability: 0.8   # P(occupied | the map says 100) per map update [p]
free_probability: 0.05      # P(occupied | the map says 0) per map update [p] ('paper': -1 on a cell once 100)
min_probability: 0.02       # clamp of the per-cell estimate [p]
max_probability: 0.98       # clamp [p]
spatial_sigma_m: 0.0625     # Gaussian pose/sensor uncertainty spread around occupied cells [m]; 0 = off
free_as_unknown: false      # export free (< 0.1) as -1, literally as Table 1
publish_percent: false      # also publish prob_map_percent (continuous probability in percent)
