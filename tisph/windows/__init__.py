"""The live windows: the 2D (ti.GUI) and 3D (GGUI) windows, the session that drives either between steps,
their keys and controls, and the screen buffers read on the device."""
