"""The 3D live window (ti.ui / GGUI): placeholder until written."""
from .params import InputError


def check_vulkan():
    raise InputError("--gui in 3D: not available yet")
