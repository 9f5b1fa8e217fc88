"""mjfloat: MuJoCo bodies that float on irregular ocean waves, on the CPU and batched on the GPU."""

from mjfloat.hydro import Hydro, detach, load
from mjfloat.mjcf import compile_model
from mjfloat.ocean import Ocean, water_at
from mjfloat.rollout import rollout
from mjfloat.types import FFTOption, GerstnerWave, HydroOption, OceanData, OceanKind

__all__ = ["FFTOption", "GerstnerWave", "Hydro", "HydroOption", "Ocean", "OceanData", "OceanKind", "compile_model",
           "detach", "load", "rollout", "water_at"]
__version__ = "0.1.0"
