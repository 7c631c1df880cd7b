"""A sweep specification: a TOML file naming a preset or a scene, fixed values, derived values and axes.

    preset = "fig7-tipstreaming"   # or scene = "shear_drop" (exactly one of the two)
    dim = 2                        # optional, like `run`: 2, the preset's or the scene's res and t_end
    res = 15
    t_end = 50
    arch = "cuda"                  # optional run options of every case: --arch, --precision
    [set]                          # fixed parameter values (--set)
    Ca = 0.4
    [derive]                       # parameters computed per case: numbers, parameter names, + - * / **, ()
    alpha_hat_ratio = "1 / (1 - beta * gamma0)"
    [axes]                         # the full product of the axes ...
    Pe_s = [1, 10, 100]
    beta = [0.3333333333333333]
    # ... or [[axes]] tables: the union of their products, duplicate cases removed

load() checks everything before any case exists: the keys, the parameter names, every axis value against
its Param, and then every case's values as `python -m tisph run` would check them (check_run: the preset, the
run options, the ranges and consistency checks, and the checks of the box and parameter pairs that the scene's
build makes, Scene.check), without building a particle and without the memory check: those belong to the
machine that runs the case, whose `run` makes both (a case that does not fit there is its row, exit code 2).
So a map can be redrawn (--map-only) and a cluster sweep launched from a machine far smaller than the cases.
Derive expressions see the case's values before any derivation: the scene's default, the preset's value, [set]
or the case's axis value. Any fault is one InputError line naming the file and the key (exit code 2, nothing
written).
"""
from __future__ import annotations

import ast
import itertools
import json
import math
import operator
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

from tisph.model.params import RES_RANGE, InputError, parse_res
from tisph.scenes import SCENES
from tisph.scenes.presets import PRESETS, apply_preset

KEYS = ("preset", "scene", "dim", "res", "t_end", "arch", "precision", "set", "derive", "axes")
OPERATORS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
             ast.Pow: operator.pow, ast.USub: operator.neg, ast.UAdd: operator.pos}
SCALAR = (bool, int, float, str)
NODES = (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Name, ast.Load, ast.Constant, *OPERATORS)
ALLOWED = "numbers, parameter names, + - * / ** and parentheses"


@dataclass(frozen=True)
class Case:
    name: str  # folder name under OUT/cases, from the axis values
    axes: dict  # axis name -> the case's value (every axis of the sweep)
    arguments: tuple  # the `python -m tisph` arguments that define the case (no --out and run options)
    parameters: dict  # every scene parameter as the run resolves it
    t_end: float


@dataclass(frozen=True)
class Sweep:
    path: Path
    label: str  # "preset NAME" or "scene NAME"
    axis_names: tuple
    cases: tuple


def set_text(value) -> str:
    """A parsed parameter value as `--set` text that parses back to the same value."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def name_text(value) -> str:
    """A value as it appears in a case name: 6 significant digits, filesystem-safe characters only."""
    text = f"{value:.6g}" if isinstance(value, float) else set_text(value)
    return re.sub(r"[^A-Za-z0-9._+-]", "_", text)


def is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


class Expression:
    """A derive expression: numbers, parameter names, + - * / ** and parentheses (checked with ast)."""

    def __init__(self, key: str, text, names):
        self.key = key
        if not isinstance(text, str):
            raise InputError(f"{key} = {text!r}: allowed a string expression, e.g. \"1 / (1 - beta * gamma0)\"")
        try:
            self.tree = ast.parse(text.strip(), mode="eval")
        except SyntaxError:
            raise InputError(f"{key} = {text!r}: not an expression (allowed: {ALLOWED})") from None
        for node in ast.walk(self.tree):
            if not isinstance(node, NODES):
                raise InputError(f"{key} = {text!r}: '{type(node).__name__}' is not allowed (allowed: {ALLOWED})")
            if isinstance(node, ast.Constant) and not is_number(node.value):
                raise InputError(f"{key} = {text!r}: constant {node.value!r} is not a number")
            if isinstance(node, ast.Name) and node.id not in names:
                raise InputError(f"{key} = {text!r}: '{node.id}' is not a parameter it may use: allowed "
                                 f"{', '.join(sorted(names))}")
        self.text = text

    def evaluate(self, values: dict) -> float:
        """The value in floating point for these parameter values; InputError if it is not a finite number."""

        def ev(node):
            if isinstance(node, ast.Expression):
                return ev(node.body)
            if isinstance(node, ast.Constant):
                return float(node.value)
            if isinstance(node, ast.Name):
                if not is_number(values[node.id]):
                    raise InputError(f"{self.key} = {self.text!r}: '{node.id}' = {values[node.id]!r} is not a number")
                return float(values[node.id])
            if isinstance(node, ast.UnaryOp):
                return OPERATORS[type(node.op)](ev(node.operand))
            return OPERATORS[type(node.op)](ev(node.left), ev(node.right))

        try:
            result = ev(self.tree)
        except (ZeroDivisionError, OverflowError) as err:
            raise InputError(f"{self.key} = {self.text!r}: {err}") from None
        if not isinstance(result, float) or not math.isfinite(result):
            raise InputError(f"{self.key} = {self.text!r}: gives {result!r}, allowed a finite real number")
        return result


def read_toml(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError("no such file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(f"unreadable ({type(err).__name__})") from None
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"not valid TOML ({err})") from None


def target(spec: dict):
    """(preset name or None, scene) of the spec: exactly one of `preset` and `scene`."""
    if ("preset" in spec) == ("scene" in spec):
        raise InputError(f"give exactly one of 'preset' ({', '.join(PRESETS)}) and 'scene' ({', '.join(SCENES)})")
    if "preset" in spec:
        preset = spec["preset"]
        if not isinstance(preset, str) or preset not in PRESETS:
            raise InputError(f"preset = {preset!r}: allowed one of {', '.join(PRESETS)}")
        return preset, SCENES[PRESETS[preset].scene]
    if not isinstance(spec["scene"], str) or spec["scene"] not in SCENES:
        raise InputError(f"scene = {spec['scene']!r}: allowed one of {', '.join(SCENES)}")
    return None, SCENES[spec["scene"]]


def run_settings(spec: dict, preset: str | None, scene) -> tuple:
    """(dim, res, t_end), checked, with run's defaults where the spec gives none."""
    dim = spec.get("dim", 2)
    if not isinstance(dim, int) or isinstance(dim, bool) or dim not in scene.dims:
        raise InputError(f"dim = {dim!r}: allowed {' or '.join(map(str, scene.dims))} for scene {scene.name}")
    res = spec.get("res", scene.default_res)
    try:
        res = parse_res(res if is_number(res) else None, scene.reference_length)
    except InputError:
        raise InputError(f"res = {res!r}: allowed a number of particles per {scene.reference_length} in "
                         f"[{RES_RANGE[0]}, {RES_RANGE[1]}]") from None
    default = PRESETS[preset].end_time(dim) if preset else scene.default_t_end
    t_end = spec.get("t_end", default)
    if not is_number(t_end) or not 0 < t_end < math.inf:
        raise InputError(f"t_end = {t_end!r}: allowed a positive end time")
    return dim, res, float(t_end)


def parameter_key(scene, table: str, key: str):
    """The scene's Param for `table.key`; InputError naming the scene's parameters if there is none."""
    if key not in scene.params.by_name:
        raise InputError(f"{table}.{key}: unknown parameter: scene {scene.name} takes "
                         f"{', '.join(scene.params.by_name)}")
    return scene.params.by_name[key]


def scalar(table: str, key: str, value, param):
    """A [set] or axis value parsed by its Param."""
    if not isinstance(value, SCALAR):
        raise InputError(f"{table}.{key} = {value!r}: allowed a single value, {param.allowed()}")
    try:
        return param.parse(value)
    except InputError as err:
        raise InputError(f"{table}.{key} = {value!r}: {err}") from None


def axis_tables(spec: dict, scene, fixed: dict) -> list[dict]:
    """The [axes] table or [[axes]] tables, as {name: [parsed values]} each; `fixed` maps the parameters
    that [set] or [derive] give to that table's name."""
    if "axes" not in spec:
        raise InputError("no [axes]: allowed a table of parameter = [values], or [[axes]] tables")
    raw = spec["axes"]
    tables = [raw] if isinstance(raw, dict) else raw
    if not isinstance(tables, list) or not tables or not all(isinstance(t, dict) for t in tables):
        raise InputError("axes: allowed a table of parameter = [values], or a non-empty array of such tables")
    out = []
    for i, table in enumerate(tables):
        where = "axes" if isinstance(raw, dict) else f"axes[{i}]"
        if not table:
            raise InputError(f"{where}: empty, allowed at least one parameter = [values]")
        parsed = {}
        for key, values in table.items():
            param = parameter_key(scene, where, key)
            if key in fixed:
                raise InputError(f"{where}.{key}: also in [{fixed[key]}]; a parameter is an axis or "
                                 f"{'fixed' if fixed[key] == 'set' else 'derived'}, not both")
            if not isinstance(values, list) or not values:
                raise InputError(f"{where}.{key} = {values!r}: allowed a non-empty list of values, {param.allowed()}")
            parsed[key] = [scalar(where, key, v, param) for v in values]
        out.append(parsed)
    return out


def load(path, out: Path, settings: dict | None = None) -> Sweep:
    """The checked sweep of the spec file at `path`, every case prepared as `run` would for its folder
    OUT/cases/NAME (InputError else). `settings` (res, t_end, arch) given on the command line replace the spec's."""
    path = Path(path)
    try:
        spec = read_toml(path)
        return build(path, {**spec, **{k: v for k, v in (settings or {}).items() if v is not None}}, Path(out))
    except InputError as err:
        raise InputError(f"{path}: {err}") from None


def build(path: Path, spec: dict, out: Path) -> Sweep:
    unknown = [k for k in spec if k not in KEYS]
    if unknown:
        raise InputError(f"unknown key '{unknown[0]}': allowed {', '.join(KEYS)}")
    preset, scene = target(spec)
    dim, res, t_end = run_settings(spec, preset, scene)
    backend = {k: spec[k] for k in ("arch", "precision") if k in spec}  # run options: --arch, --precision
    for key, value in backend.items():
        if not isinstance(value, str):
            raise InputError(f"{key} = {value!r}: allowed a name, as `run --{key}` takes it")
    for table in ("set", "derive"):
        if not isinstance(spec.get(table, {}), dict):
            raise InputError(f"{table}: allowed a table [{table}] of parameter = value")
    fixed = {k: scalar("set", k, v, parameter_key(scene, "set", k)) for k, v in spec.get("set", {}).items()}
    derive = {}
    for key, text in spec.get("derive", {}).items():
        parameter_key(scene, "derive", key)
        if key in fixed:
            raise InputError(f"derive.{key}: also in [set]; a parameter is fixed or derived, not both")
        derive[key] = text
    names = set(scene.params.by_name) - set(derive)
    derive = {k: Expression(f"derive.{k}", text, names) for k, text in derive.items()}
    tables = axis_tables(spec, scene, {**{k: "set" for k in fixed}, **{k: "derive" for k in derive}})
    axis_names = tuple(dict.fromkeys(k for t in tables for k in t))
    cases, seen, names_used = [], set(), {}
    for table in tables:
        for combo in itertools.product(*table.values()):
            case = make_case(scene, preset, (dim, res, t_end), fixed, derive, dict(zip(table, combo)), axis_names,
                             out, backend)
            identity = json.dumps(case.parameters, sort_keys=True)
            if identity in seen:
                continue
            if case.name in names_used:
                raise InputError(f"cases {names_used[case.name]} and {case.axes} both get the folder name "
                                 f"'{case.name}' (6 significant digits): make the axis values differ more")
            seen.add(identity)
            names_used[case.name] = case.axes
            cases.append(case)
    label = f"preset {preset}" if preset else f"scene {scene.name}"
    return Sweep(path, label, axis_names, tuple(cases))


def make_case(scene, preset, settings, fixed, derive, point, axis_names, out: Path, backend: dict) -> Case:
    """One case: its values before derivation, the derived values, then the run's checks (check_run; backend:
    the spec's arch and precision, if it gives them)."""
    dim, res, t_end = settings
    given = {**fixed, **point}
    overrides = apply_preset(preset, None, given, t_end, dim)[1] if preset else given
    label = ",".join(f"{k}={name_text(v)}" for k, v in point.items())
    try:
        values = scene.resolve(overrides)
        for key, expr in derive.items():
            given[key] = scalar("derive", key, expr.evaluate(values), scene.params.by_name[key])
        axes = {k: values[k] for k in axis_names}  # no axis is derived: these are the run's values
        name = ",".join(f"{k}={name_text(v)}" for k, v in axes.items())
        sets = {k: set_text(v) for k, v in given.items()}
        parameters = check_run(scene, preset, dim, res, t_end, dict(sets), **backend)
    except InputError as err:
        raise InputError(f"case {label}: {err}") from None
    head = ["run", "--preset", preset] if preset else ["run", scene.name]
    arguments = (*head, "--dim", str(dim), "--res", str(res), "--t-end", repr(t_end),
                 *itertools.chain.from_iterable((f"--{k}", v) for k, v in backend.items()),
                 *itertools.chain.from_iterable(("--set", f"{k}={v}") for k, v in sets.items()))
    return Case(name, axes, arguments, json.loads(json.dumps(parameters)), t_end)


def check_run(scene, preset, dim: int, res, t_end: float, sets: dict, arch: str = "cpu",
              precision: str | None = None) -> dict:
    """Every parameter of `python -m tisph run` with these arguments (`sets`: the --set texts) as its
    run.prepare() resolves them, after the checks prepare() makes that need no particle (the preset, --arch and
    --precision: solver.check_backend; the ranges and consistency of the values; the scene's build checks,
    Scene.check); InputError else. No memory check and no build: the run makes both on the machine that runs
    it."""
    from tisph.sph.solver import check_backend

    overrides = dict(sets)
    if preset is not None:
        _, overrides, _ = apply_preset(preset, scene.name, overrides, t_end, dim)
    check_backend(arch, precision)
    values = scene.resolve(overrides)
    scene.check(values, dim, parse_res(res, scene.reference_length))
    return values
