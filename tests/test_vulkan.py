"""The Vulkan backend against the CPU (on CI: Mesa's software driver lavapipe, which .ci/run installs).

Each case runs `python -m tisph run` in two subprocesses (a Taichi runtime of its own each), --arch vulkan and
--arch cpu, both --precision f32, and compares what the run reports. The vulkan-cpu tolerances are about 100
times the differences measured with lavapipe (Mesa 22.3.6, LLVM 15), quoted at each test: the two backends run
the same kernels, and the differences come only from the order of float operations (lavapipe's results do not
change with its thread count). The bound on the change of sum m_s is f32 round-off (measured 1.7e-6 on vulkan,
1.9e-6 on the cpu).

vulkan + f64 is refused (exit 2): Taichi 1.7's SPIR-V struct compiler sorts the children of each snode by
size and packs them with no alignment, so an f64 field placed after an odd total count of 4-byte elements
sits at a byte offset 4 (mod 8); its loads and stores use the element index offset // 8 and so land 4 bytes
early, on the last element of the field before it. In tisph the offsets follow the particle and cell counts:
at 352d56d `stats.escaped` shared memory with the low word of `stats.density_error` (a static drop stopped at
step 1 with "1415172736 fluid particles passed through a wall": that low word); at 3110091 the static drop at
res 10 runs with 23 of its 35 f64 fields misaligned (grid.cell_of's last entry is the low word of
interface.curvature[0]), correct only by luck. The f64 pow and exp instructions are missing there too. The
LLVM backends (cpu, cuda) lay fields out with natural alignment.
test_taichi_spirv_f64_layout is the reproducer; it fails once a Taichi upgrade fixes the layout.

Without a Vulkan device these tests are skipped, except on CI (CI set), where that is a failure.
"""
import json

import numpy as np
import pytest

from launch import python, require, tisph
from tisph.io.results import read_diagnostics

NO_DEVICE = "no Vulkan device: apt-get install mesa-vulkan-drivers libvulkan1"
BACKEND = {"vulkan": "vulkan", "cpu": "x64"}  # the arch Taichi reports having started


@pytest.fixture(scope="module")
def vulkan():
    """A Vulkan device Taichi really starts on: ti.init(arch=ti.vulkan) falls back to the CPU silently, so the
    probe prints the arch init_taichi reports, in a subprocess of its own."""
    probe = python("-c", "from tisph.sph.solver import init_taichi; print(init_taichi('vulkan', 'f32'))", timeout=120)
    words = probe.stdout.split()
    require(probe.returncode == 0 and words and words[-1] == "vulkan", NO_DEVICE)


def tisph_run(tmp_path, arch, args, precision=None):
    """`python -m tisph run ARGS` on one backend, f32 (vulkan's default precision: no --precision given; the
    cpu run is told --precision f32): (summary.json, diagnostics.csv as {column: array})."""
    out = tmp_path / arch
    flags = [] if precision is None else ["--precision", precision]
    proc = tisph("run", *args, "--arch", arch, *flags, "--no-render", "--quiet", "--out", out, cwd=tmp_path,
                 timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["backend"] == BACKEND[arch], summary
    assert json.loads((out / "config.json").read_text())["precision"] == "f32"
    return summary, read_diagnostics(out / "diagnostics.csv")


def both(tmp_path, args):
    vk, cpu = tisph_run(tmp_path, "vulkan", args), tisph_run(tmp_path, "cpu", args, precision="f32")
    assert vk[0]["steps"] == cpu[0]["steps"]  # dt follows |v|max: the same number of steps to t_end
    return vk, cpu


def rel(a, b):
    return abs(a - b) / abs(b)


@pytest.mark.slow
def test_static_drop_2d_laplace_jump(vulkan, tmp_path):
    """2D static drop, R/dx = 10, t = 0.5 (202 steps), the Laplace jump averaged over the second half.
    Measured: vulkan 0.993501, cpu 0.993501 (relative difference 5.6e-7), error -0.65 % on both."""
    (vk, vk_rows), (cpu, cpu_rows) = both(tmp_path, ["static_drop", "--res", "10", "--t-end", "0.5"])
    print(f"\nLaplace jump: vulkan {vk['laplace_dp']:.6f}, cpu {cpu['laplace_dp']:.6f} "
          f"(relative difference {rel(vk['laplace_dp'], cpu['laplace_dp']):.2e})")
    assert rel(vk["laplace_dp"], cpu["laplace_dp"]) < 1e-4
    assert vk["laplace_rel_error"] < 0.015  # tests/test_interface.py's bound at this resolution
    assert rel(vk_rows["kinetic_energy"][-1], cpu_rows["kinetic_energy"][-1]) < 1e-4  # measured 1.6e-6


@pytest.mark.slow
def test_shear_drop_2d_deformation(vulkan, tmp_path):
    """2D clean drop in shear (Ca = 0.2, Re = 1), res 5 in a 4 x 3 box, t = 0.5 (237 steps): Taylor
    deformation D. Measured: vulkan 0.1043623, cpu 0.1043622 (relative difference 6.2e-7)."""
    (vk, vk_rows), (cpu, cpu_rows) = both(tmp_path, ["shear_drop", "--res", "5", "--set", "Lx=4", "--set", "Lz=3",
                                                     "--t-end", "0.5"])
    print(f"\nD: vulkan {vk['D']:.7f}, cpu {cpu['D']:.7f} (relative difference {rel(vk['D'], cpu['D']):.2e})")
    assert vk["D"] > 0.05  # the drop deforms
    assert rel(vk["D"], cpu["D"]) < 1e-4
    assert rel(vk_rows["drop_volume"][-1], cpu_rows["drop_volume"][-1]) < 1e-5  # measured 7.6e-8


@pytest.mark.slow
def test_surfactant_3d_half_box_mass(vulkan, tmp_path):
    """3D surfactant drop in shear (preset fig2-surfactant), half box (mirror at y = 0), res 4, t = 0.05 (32
    steps, 4096 fluid particles): sum m_s is conserved to f32 round-off. Measured over the 33 rows: vulkan's
    largest change 1.7e-6 relative, its largest difference to the cpu run 4.5e-7; D relative difference 5.6e-4
    (D is 9.35e-6 this early), kinetic energy 4.6e-7."""
    (vk, vk_rows), (cpu, cpu_rows) = both(tmp_path, ["--preset", "fig2-surfactant", "--dim", "3", "--res", "4",
                                                     "--set", "half_y=true", "--t-end", "0.05"])
    m_vk, m_cpu = vk_rows["surfactant_mass"], cpu_rows["surfactant_mass"]
    drift = np.max(np.abs(m_vk / m_vk[0] - 1.0))
    diff = np.max(np.abs(m_vk / m_cpu - 1.0))
    print(f"\nsum m_s: vulkan {m_vk[0]:.7f} -> {m_vk[-1]:.7f}, largest change {drift:.2e}, largest difference to "
          f"cpu {diff:.2e}")
    assert len(m_vk) == len(m_cpu) and m_vk[0] > 0
    assert drift < 1e-5
    assert diff < 1e-5
    assert rel(vk_rows["kinetic_energy"][-1], cpu_rows["kinetic_energy"][-1]) < 1e-4
    assert rel(vk["D"], cpu["D"]) < 0.02


def test_vulkan_f64_is_refused(tmp_path):
    """Needs no device: prepare() refuses the pair before Taichi starts."""
    out = tmp_path / "out"
    proc = tisph("run", "static_drop", "--res", "10", "--arch", "vulkan", "--precision", "f64", "--no-render",
                 "--quiet", "--out", out, cwd=tmp_path, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --arch vulkan --precision f64: not supported"), lines
    assert not out.exists()


LAYOUT_REPRO = """
import numpy as np, taichi as ti
ti.init(arch=ti.vulkan, log_level=ti.ERROR)
pre = ti.field(ti.i32, 3)  # 12 bytes
f = ti.field(ti.f64, 2)    # laid out after pre (fields sorted by size): at byte 12 here, at 16 on the cpu
@ti.kernel
def fill():
    for i in range(3):
        pre[i] = -1
@ti.kernel
def put(a: ti.f64):
    f[0] = a
fill()
put(np.array([0x3FF0000012345678], dtype=np.uint64).view(np.float64)[0])  # low word 0x12345678
print(ti.lang.impl.current_cfg().arch.name, f.snode.parent().ptr.offset_bytes_in_parent_cell,
      hex(int(pre.to_numpy()[2]) & 0xFFFFFFFF))
"""


def test_taichi_spirv_f64_layout(vulkan, tmp_path):
    """The cause of the vulkan + f64 refusal: f[0] = a writes a's low word over pre[2]. Measured: 'vulkan 12
    0x12345678' (the cpu prints 'x64 16 0xffffffff'). If this fails after a Taichi upgrade, the layout may be
    fixed: run tisph on vulkan in f64 and revisit the refusal in tisph/app/run.py prepare()."""
    script = tmp_path / "repro.py"  # a file: Taichi reads the kernels' source
    script.write_text(LAYOUT_REPRO)
    proc = python(script, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.split()[-3:] == ["vulkan", "12", "0x12345678"], proc.stdout
