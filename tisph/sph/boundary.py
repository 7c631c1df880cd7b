"""Boundaries of the shear box: periodic wrap, symmetry planes, moving no-slip walls.

- Periodic axes: positions wrapped into [lo, hi); pairs use the minimum image (tisph/sph/neighbors.py).
- Mirror axis (y in 3D): neighbours are also seen mirrored in the planes (tisph/sph/neighbors.py); a particle that
  crosses a plane is reflected back with its normal velocity reversed.
- Walls at z = +-Lz/2: dummy particles with the generalised wall condition of Adami, Hu & Adams 2012
  (JCP 231, eqs. 22, 23, 27): p_w = [sum_f p_f W_wf + (g - a_w) . sum_f rho_f r_wf W_wf] / sum_f W_wf with
  g = 0 and a_w = 0 (walls move at constant speed), rho_w from the inverted EOS, and for the viscous term
  only the no-slip velocity u_w = 2 u_wall - sum_f v_f W_wf / sum_f W_wf.
"""
import taichi as ti

from tisph.model.numerics import EOS_EXPONENT
from tisph.model.setup import WALL


@ti.data_oriented
class ShearBox:
    def __init__(self, sim):
        self.s = sim

    @ti.func
    def wall_velocity(self, x):
        """+u_wall along x for the upper wall, -u_wall for the lower one."""
        s = self.s
        u = ti.Vector.zero(s.real, s.dim)
        u[0] = s.live[None].u_wall if x[s.dim - 1] > 0.0 else -s.live[None].u_wall
        return u

    @ti.func
    def confine(self, i):
        """Wrap periodic axes; reflect at symmetry planes."""
        s, g = self.s, self.s.grid
        for a in ti.static(range(s.dim)):
            if ti.static(g.periodic[a]):
                s.x[i][a] -= g.length[a] * ti.floor((s.x[i][a] - g.lo[a]) / g.length[a])
            if ti.static(a == g.mirror_axis):
                if s.x[i][a] < g.lo[a]:
                    s.x[i][a] = 2.0 * g.lo[a] - s.x[i][a]
                    s.v[i][a] = -s.v[i][a]
                if s.x[i][a] > g.hi[a]:
                    s.x[i][a] = 2.0 * g.hi[a] - s.x[i][a]
                    s.v[i][a] = -s.v[i][a]

    @ti.kernel
    def walls(self):
        """Extrapolated pressure, density, volume and no-slip velocity of every dummy particle; the fluid's
        own velocity into v_visc for the others (tisph/sph/fluid.py viscous_velocity)."""
        self.walls_pass()

    @ti.func
    def walls_pass(self):
        s, nb = self.s, self.s.grid
        for w in range(s.n):
            if s.kind[w] == WALL:
                sum_w, sum_p = 0.0, 0.0
                sum_v = ti.Vector.zero(s.real, s.dim)
                for k in range(nb.count[w]):
                    f, img, r = nb.pair(w, k)  # walls list fluid neighbours only
                    wgt = s.kernel.w(r.norm())
                    sum_w += wgt
                    sum_p += s.p[f] * wgt
                    sum_v += nb.reflect(s.v[f], img) * wgt
                u_wall = self.wall_velocity(s.x[w])
                p_w, v_f = s.live[None].p0 + s.live[None].b, u_wall
                if sum_w > 0.0:
                    p_w, v_f = sum_p / sum_w, sum_v / sum_w
                ratio = ti.max((p_w - s.live[None].b) / s.live[None].p0, 1e-6)
                s.p[w] = p_w
                s.rho[w] = s.rho0[s.phase[w]] * ratio ** (1.0 / EOS_EXPONENT)
                s.vol[w] = s.mass[s.phase[w]] / s.rho[w]
                s.v_visc[w] = 2.0 * u_wall - v_f
            else:
                s.v_visc[w] = s.v[w]
