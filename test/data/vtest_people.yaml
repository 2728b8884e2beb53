# Hand-checked person boxes in OpenCV's sample video vtest.avi (opencv-doc:
# /usr/share/doc/opencv-doc/examples/data/vtest.avi, 768x576 px, 10 fps, 795 frames).
# Ground truth for the DVS report (scripts/dvs_report), made without the event model:
# box centres are OpenCV HOG people detections (every 5th frame, winStride 8, scale 1.05),
# linked by hand into one person each and checked by eye on crops of the frames; "still" persons
# stand on the spot for the whole range (they talk or wait), "moving" persons walk through it.
# Between keyframes the centre is interpolated linearly. Box size is the person's body
# (about 0.75 x the HOG window height, 1/3 of that wide), centred on the detection.
#   frames: [first, last] frame index (inclusive, 0-based)
#   size_px: [width, height] of the box [px]
#   keyframes: [[frame, centre_x_px, centre_y_px], ...] (a still person has one or two)
persons:
  - name: still_man_by_the_sign
    state: still
    frames: [110, 140]
    size_px: [36, 98]
    keyframes: [[110, 387, 221], [140, 396, 224]]
  - name: still_man_right
    state: still
    frames: [550, 600]
    size_px: [36, 108]
    keyframes: [[550, 656, 359], [600, 656, 360]]
  - name: walker_to_the_left_a
    state: moving
    frames: [275, 295]
    size_px: [36, 104]
    keyframes: [[275, 450, 281], [280, 424, 275], [285, 398, 266], [290, 372, 270], [295, 353, 256]]
  - name: walker_to_the_right
    state: moving
    frames: [315, 365]
    size_px: [34, 104]
    keyframes: [[315, 606, 222], [320, 610, 224], [325, 618, 235], [330, 632, 242], [335, 642, 248],
                [340, 655, 258], [345, 668, 264], [350, 685, 272], [355, 696, 278], [360, 719, 288],
                [365, 736, 302]]
  - name: walker_to_the_left_b
    state: moving
    frames: [510, 540]
    size_px: [36, 106]
    keyframes: [[510, 554, 274], [515, 532, 263], [520, 507, 257], [525, 492, 244], [530, 475, 238],
                [535, 464, 232], [540, 452, 218]]
  - name: walker_up_left
    state: moving
    frames: [685, 715]
    size_px: [39, 118]
    keyframes: [[685, 148, 384], [690, 137, 370], [695, 130, 358], [700, 122, 344], [705, 104, 332],
                [710, 84, 320], [715, 74, 310]]
  - name: walker_up_right
    state: moving
    frames: [510, 550]
    size_px: [34, 100]
    keyframes: [[510, 729, 276], [515, 704, 269], [520, 680, 254], [525, 656, 252], [530, 640, 242],
                [535, 631, 230], [540, 624, 222], [545, 615, 214], [550, 614, 212]]
