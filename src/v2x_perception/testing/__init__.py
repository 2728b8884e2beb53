"""Helpers for the package's tests (rostest harness). Import rospy only where needed."""
