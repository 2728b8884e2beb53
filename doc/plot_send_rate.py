#!/usr/bin/python3
"""Plot the OBU's object-list send rate against vehicle speed (the README's figure).

Usage: ``PYTHONPATH=src /usr/bin/python3 doc/plot_send_rate.py [out.png]``
(default output: ``doc/obu_send_rate.png``). Runs the real :class:`SendRatePolicy`.
"""

import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src"))
from v2x_perception.obu.rate_policy import simulate, steady_rate_hz  # noqa: E402


def _rate_with_pedestrians(speed_mps, check_period_s=0.02, duration_s=20.0):
    sends = simulate(lambda t: ((speed_mps * t, 0.0), (speed_mps, 0.0)), duration_s,
                     check_period_s, pedestrians=lambda t: (1,))
    times = [t for t, _ in sends if t >= duration_s / 2.0]
    return (len(times) - 1) / (times[-1] - times[0])


def main(out_path):
    speeds_kmh = np.linspace(0.0, 200.0, 201)
    ideal = np.clip(speeds_kmh / 3.6 / 4.0, 1.0, 10.0)
    rate = [steady_rate_hz(v / 3.6) for v in speeds_kmh]
    rate_ped = [_rate_with_pedestrians(v / 3.6) for v in speeds_kmh]
    fig, ax = plt.subplots(figsize=(7.0, 4.2), dpi=120)
    ax.plot(speeds_kmh, ideal, "k--", lw=1, label="ideal: v / 4 m, clamped to 1..10 Hz")
    ax.plot(speeds_kmh, rate, lw=2, label="SendRatePolicy (20 ms checks), no pedestrians")
    ax.plot(speeds_kmh, rate_ped, lw=1.5, label="with pedestrians (CPM 500 ms rule)")
    for v in (10.0, 50.0, 144.0):
        r = steady_rate_hz(v / 3.6)
        ax.plot([v], [r], "o", color="C3")
        ax.annotate("%g km/h: %.2f Hz" % (v, r), (v, r), textcoords="offset points",
                    xytext=(6, -14 if v > 100 else 6), fontsize=8)
    ax.set_xlabel("vehicle speed [km/h]")
    ax.set_ylabel("object-list send rate [Hz]")
    ax.set_title("OBU send rate (ETSI CAM rules: 4 m / 4 deg / 0.5 m/s, 0.1..1 s)")
    ax.set_ylim(0, 11)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out_path)
    print("wrote %s" % out_path)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else
         os.path.join(os.path.dirname(os.path.abspath(__file__)), "obu_send_rate.png"))
