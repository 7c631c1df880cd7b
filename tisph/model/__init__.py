"""The physical set-up and the numerics derived from it, in numpy only (no Taichi): the Setup a scene builds,
the parameters and their checks, the kernels' numpy side, the surfactant models, the grid arithmetic, and the
time-step and sound-speed derivation. The lowest layer: it imports nothing else of tisph."""
