"""The smoothing kernels of tisph/model/kernels.py (formulas there, docs/equations.md tag K) as Taichi
functions; the kernel, h and the dimension are compile-time constants."""
import taichi as ti

from tisph.model.kernels import GRADIENT_AT_ZERO, SmoothingKernel


@ti.data_oriented
class Kernel(SmoothingKernel):
    """W, dW/dr and F = (dW/dr)/r as Taichi functions, beside the numpy ones of SmoothingKernel."""

    @ti.func
    def w(self, r):
        q = r / self.h
        s = 0.0
        if ti.static(self.name == "quintic"):
            if q < 3.0:
                s = (3.0 - q) ** 5
                if q < 2.0:
                    s -= 6.0 * (2.0 - q) ** 5
                    if q < 1.0:
                        s += 15.0 * (1.0 - q) ** 5
        elif ti.static(self.name == "wendland_c2"):
            if q < 2.0:
                s = (1.0 - 0.5 * q) ** 4 * (2.0 * q + 1.0)
        else:
            if q < 2.0:
                s = (1.0 - 0.5 * q) ** 6 * ((35.0 / 12.0) * q * q + 3.0 * q + 1.0)
        return self.sigma * s

    @ti.func
    def dw_dr(self, r):
        """Scalar derivative dW/dr (<= 0); grad_i W_ij = r_ij / r * dW/dr."""
        q = r / self.h
        s = 0.0
        if ti.static(self.name == "quintic"):
            if q < 3.0:
                s = -5.0 * (3.0 - q) ** 4
                if q < 2.0:
                    s += 30.0 * (2.0 - q) ** 4
                    if q < 1.0:
                        s -= 75.0 * (1.0 - q) ** 4
        elif ti.static(self.name == "wendland_c2"):
            if q < 2.0:
                s = -5.0 * q * (1.0 - 0.5 * q) ** 3
        else:
            if q < 2.0:
                s = -(14.0 / 3.0) * q * (1.0 + 2.5 * q) * (1.0 - 0.5 * q) ** 5
        return self.sigma * s / self.h

    @ti.func
    def f(self, r):
        """F = (dW/dr)/r (<= 0), so that grad_i W_ij = F r_ij; its limit at r = 0 (a particle and its own
        mirror image on the plane), where the quotient is 0/0."""
        out = self.sigma * GRADIENT_AT_ZERO[self.name] / self.h**2
        if r > 0.0:
            out = self.dw_dr(r) / r
        return out
