"""SPH smoothing kernels W(r, h): the paper's quintic spline and the Wendland C2 and C4 functions.

With q = r/h (terms dropped outside their range; docs/equations.md, tag K):
- quintic spline, support 3h (Morris, Fox & Zhu 1997; the paper's kernel):
    W = sigma_d [(3-q)^5 - 6(2-q)^5 + 15(1-q)^5],
    sigma_1 = 1/(120 h), sigma_2 = 7/(478 pi h^2), sigma_3 = 1/(120 pi h^3);
- Wendland C2, support 2h (Wendland 1995; Dehnen & Aly 2012, MNRAS 425, their table 1 with H = 2h):
    W = sigma_d (1 - q/2)^4 (2q + 1),  sigma_2 = 7/(4 pi h^2), sigma_3 = 21/(16 pi h^3);
    dW/dq = -5 sigma_d q (1 - q/2)^3;
- Wendland C4, support 2h: W = sigma_d (1 - q/2)^6 (35/12 q^2 + 3q + 1), sigma_2 = 9/(4 pi h^2),
    sigma_3 = 495/(256 pi h^3);  dW/dq = -14/3 sigma_d q (1 + 5/2 q) (1 - q/2)^5.
Each integrates to 1 over space. F(r) = (dW/dr)/r, the factor of every gradient (grad_i W_ij = F r_ij), is
finite at r = 0 for all three (dW/dq vanishes linearly there): F(0) = sigma_d c_0 / h^2 with c_0 the limit of
(dW/dq)/q, -120 for the quintic (dW/dq = -5 (24 q - 24 q^3 + 10 q^4) on q < 1), -5 for C2 and -14/3 for C4.
A particle on a mirror plane meets its own image at r = 0, where the quotient alone would be 0/0.
The kernel is a compile-time choice (ti.static): the scene parameter `kernel`. With support 2h the Wendland
kernels reach as far as the quintic at h_factor 1.5 (radius 3 dx).
"""
import math

import numpy as np

KERNELS = ("quintic", "wendland_c2", "wendland_c4")
SUPPORT_FACTOR = {"quintic": 3.0, "wendland_c2": 2.0, "wendland_c4": 2.0}  # support radius / h
GRADIENT_AT_ZERO = {"quintic": -120.0, "wendland_c2": -5.0, "wendland_c4": -14.0 / 3.0}  # lim (dW/dq)/q, q -> 0


def normalisation(dim: int, h: float, kernel: str = "quintic") -> float:
    """sigma_d: the integral of W over space is 1."""
    table = {
        "quintic": {1: 1.0 / (120.0 * h), 2: 7.0 / (478.0 * math.pi * h**2), 3: 1.0 / (120.0 * math.pi * h**3)},
        "wendland_c2": {2: 7.0 / (4.0 * math.pi * h**2), 3: 21.0 / (16.0 * math.pi * h**3)},
        "wendland_c4": {2: 9.0 / (4.0 * math.pi * h**2), 3: 495.0 / (256.0 * math.pi * h**3)},
    }[kernel]
    if dim not in table:
        raise ValueError(f"kernel {kernel} is defined here for dimensions {sorted(table)}, not {dim}")
    return table[dim]


class SmoothingKernel:
    """W and dW/dr in numpy (set-up, lattice sums, tests, post-processing); the kernel, h and the dimension
    fixed at construction. sph/kernel.py's Kernel adds the same functions for Taichi."""

    def __init__(self, dim: int, h: float, name: str = "quintic"):
        if name not in KERNELS:
            raise ValueError(f"unknown kernel {name!r}: one of {', '.join(KERNELS)}")
        self.dim, self.h, self.name = dim, h, name
        self.sigma = normalisation(dim, h, name)

    def w_numpy(self, r):
        """The same kernel in numpy, for tests and post-processing."""
        q = np.asarray(r, dtype=float) / self.h
        if self.name == "quintic":
            s = np.where(q < 3, (3 - q) ** 5, 0.0)
            s -= np.where(q < 2, 6 * (2 - q) ** 5, 0.0)
            s += np.where(q < 1, 15 * (1 - q) ** 5, 0.0)
        else:
            t = np.clip(1.0 - 0.5 * q, 0.0, None)
            s = t**4 * (2 * q + 1) if self.name == "wendland_c2" else t**6 * (35 / 12 * q**2 + 3 * q + 1)
        return self.sigma * s

    def dw_dr_numpy(self, r):
        """dW/dr in numpy (<= 0)."""
        q = np.asarray(r, dtype=float) / self.h
        if self.name == "quintic":
            s = np.where(q < 3, -5 * (3 - q) ** 4, 0.0) + np.where(q < 2, 30 * (2 - q) ** 4, 0.0)
            s -= np.where(q < 1, 75 * (1 - q) ** 4, 0.0)
        elif self.name == "wendland_c2":
            s = -5 * q * np.clip(1.0 - 0.5 * q, 0.0, None) ** 3
        else:
            s = -(14 / 3) * q * (1 + 2.5 * q) * np.clip(1.0 - 0.5 * q, 0.0, None) ** 5
        return self.sigma * s / self.h

    def lattice_pair_sum(self, dx: float) -> float:
        """sum_j dx^d |dW/dr| / r over the neighbours of a particle of the full lattice (spacing dx): the
        diagonal of the pair Laplacian 2 sum_j V_j (f_i - f_j) F_ij per unit diffusivity, halved."""
        reach = int(np.ceil(SUPPORT_FACTOR[self.name] * self.h / dx))
        axis = dx * np.arange(-reach, reach + 1)
        r = np.linalg.norm(np.stack(np.meshgrid(*([axis] * self.dim), indexing="ij"), -1).reshape(-1, self.dim), axis=1)
        r = r[r > 0]
        return float(np.sum(np.abs(self.dw_dr_numpy(r)) / r) * dx**self.dim)
