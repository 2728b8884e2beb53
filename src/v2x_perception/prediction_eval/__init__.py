"""Validation of the occupancy prediction (project issue 6): metrics, baselines, bag evaluation.

* :mod:`.metrics` -- ROS-free scores of a predicted occupancy grid against the true future
  occupancy (Brier, Soft-IoU and PR-AUC as in the Waymo occupancy and flow challenge, ROC-AUC,
  reliability table and ECE) and of predicted positions (ADE / FDE).
* :mod:`.baselines` -- ROS-free reference predictors: constant velocity with sampled heading
  (Monte Carlo, seeded) and "nothing moves".
* :mod:`.evaluation` -- reads a demo bag (rosbag) and scores the four models.
* :mod:`.fig7` -- the paper's Fig. 7 (X, Y, t plot of the prediction) from a bag.
"""
