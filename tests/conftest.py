"""Shared test setup: every Warp kernel runs on Warp's CPU device, so the suite runs without a GPU."""

import os

os.environ.setdefault("MUJOCO_GL", "osmesa")

import warp as wp

wp.config.quiet = True
wp.init()
wp.set_device("cpu")
