"""Systems defined in YAML by an instructor — no Python — parsed with the safe parser.

A file names the coordinates, the parameters (default, range, unit), the inputs, and
either the energies ``kinetic`` / ``potential`` as expressions, or ``bodies`` (point masses
with a ``position`` [x, y, z] and optionally a planar ``angle`` and ``inertia``), plus
``gravity`` (a parameter name) and ``up``. Expressions may name the time ``t`` (a support
driven as ``A cos(W t)``: :data:`~lagrangelab.mechanics.spec.TIME`). Every expression goes through
:class:`lagrangelab.mathtext.parser.Parser` with exactly the declared names (and the
coordinates' ``_dot`` rates) allowed; nothing is ever given to ``sympify``.

Errors name the file and line: ``spring_pendulum.yaml:14: potential: unknown name 'k2' …``.

>>> spec = load_system_yaml(EXAMPLES / "spring_pendulum.yaml")
>>> spec.id, [c.name for c in spec.coordinates]
('spring_pendulum', ['r', 'theta'])
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import sympy as sp
import yaml

from ..mathtext.errors import ParseError
from ..mathtext.parser import Parser
from ..mechanics.lagrange import derive
from ..mechanics.spec import (
    INPUT_LIMIT,
    TIME,
    Body,
    Camera,
    Coordinate,
    Input,
    Parameter,
    SpecError,
    SystemSpec,
    Visual,
)

__all__ = [
    "EXAMPLES",
    "LESSONS",
    "ContentError",
    "find_system_files",
    "lessons_root",
    "load_system_yaml",
    "yaml_id",
]

LESSONS = Path(__file__).resolve().parents[3] / "lessons"
EXAMPLES = LESSONS / "systems"


def lessons_root() -> Path:
    """The folder of the course: ``$LAGRANGELAB_LESSONS`` or the repository's ``lessons/``."""
    return Path(os.environ.get("LAGRANGELAB_LESSONS") or LESSONS)


class ContentError(ValueError):
    """A mistake in a content file: ``file:line: message``."""

    def __init__(self, path: Path | str, line: int | None, message: str):
        self.path, self.line, self.message = str(path), line, message
        super().__init__(f"{Path(path).name}:{line if line is not None else '?'}: {message}")

    def relative_to(self, root: Path | str) -> str:
        """The message with the file's path relative to the course folder ``root``
        (``4-robot-arms/02-elbow.md:14: …``): two chapters may both have ``01-intro.md``."""
        return f"{relative(self.path, root)}:{self.line if self.line is not None else '?'}: " + (
            self.message
        )


def relative(path: Path | str, root: Path | str) -> str:
    """``path`` relative to the course folder ``root`` (or its name, outside it)."""
    root = Path(root)
    base = root.parent if root.is_file() else root
    try:
        return Path(path).resolve().relative_to(base.resolve()).as_posix()
    except ValueError:
        return Path(path).name


YAML_ADVICE = (
    "check the indentation: keys of one mapping start in the same column, list items "
    "('- ') under their key, spaces only (no tabs); quote text containing ': ' or '#'"
)
"""The one line of advice added to a YAML syntax error (nearly always indentation)."""


def yaml_problem(exc: yaml.YAMLError) -> str:
    """A YAML error as one sentence, with :data:`YAML_ADVICE` where it is about structure."""
    problem = getattr(exc, "problem", None) or str(exc)
    if isinstance(exc, yaml.scanner.ScannerError | yaml.parser.ParserError):
        return f"{problem} ({YAML_ADVICE})"
    return problem


class _LineLoader(yaml.SafeLoader):
    """SafeLoader (no Python tags) that remembers the line of every mapping."""


def _construct_mapping(loader: _LineLoader, node: yaml.MappingNode) -> dict:
    mapping = yaml.SafeLoader.construct_mapping(loader, node, deep=True)
    mapping["__line__"] = node.start_mark.line + 1
    mapping["__lines__"] = {k.value: v.start_mark.line + 1 for k, v in node.value}
    return mapping


_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _line(d: dict, key: str | None = None) -> int | None:
    if key is not None and key in d.get("__lines__", {}):
        return d["__lines__"][key]
    return d.get("__line__")


def load_system_yaml(path: str | Path, *, derivable: bool = False) -> SystemSpec:
    """Read, validate and build the :class:`SystemSpec` of a YAML system file.

    With ``derivable`` the engine derives it too (disk-cached), so that a system it
    cannot derive is a :class:`ContentError` at the line of its energies — what the
    server answers with 422 and ``lessons check`` reports — never a crash later.
    """
    path = Path(path)
    try:
        data = yaml.load(path.read_text(encoding="utf-8"), Loader=_LineLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise ContentError(
            path, mark.line + 1 if mark else None, f"not valid YAML: {yaml_problem(exc)}"
        ) from None
    except OSError as exc:
        raise ContentError(path, None, f"cannot read: {exc}") from None
    if not isinstance(data, dict):
        raise ContentError(path, 1, "a system file is a mapping (id:, title:, coordinates: …)")
    spec = _build(path, data)
    if derivable:
        _derive_or_explain(path, data, spec)
    return spec


def _derive_or_explain(path: Path, data: dict, spec: SystemSpec) -> None:
    """Derive ``spec``; a failure becomes a ContentError at the key it comes from."""
    try:
        derive(spec)
    except (SpecError, ValueError, TypeError, ArithmeticError, NotImplementedError) as exc:
        raise ContentError(
            path, _line_of_mistake(data, str(exc)), f"the engine cannot derive this system: {exc}"
        ) from None


def _line_of_mistake(data: dict, message: str) -> int | None:
    """The line of the key a derivation or spec error is about (by what its message
    names: the dissipation function, the input power …), else of the energies."""
    for key, words in (("dissipation", "dissipation"), ("power", "input power")):
        if key in data and words in message:
            return _line(data, key)
    key = next((k for k in ("kinetic", "bodies", "potential") if k in data), None)
    return _line(data, key) if key else _line(data)


def _req(path, d: dict, key: str, kind: type | tuple = str):
    if key not in d:
        raise ContentError(path, _line(d), f"'{key}' is required")
    value = d[key]
    if not isinstance(value, kind):
        name = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        raise ContentError(path, _line(d, key), f"'{key}' must be a {name}")
    return value


def _number(path, d: dict, key: str, default=None) -> float:
    value = d.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ContentError(path, _line(d, key), f"'{key}' must be a number")
    return float(value)


VISUAL_KEYS = {"name", "shape", "at", "from", "to", "radius", "size", "angle", "color"}


def _point(path: Path, v: dict, key: str, by_name: dict, expr) -> tuple:
    """A point of a visual: a body's name (its position) or [x, y] / [x, y, z]."""
    raw = v.get(key)
    if isinstance(raw, str) and raw in by_name:
        return by_name[raw]
    if not (isinstance(raw, list) and len(raw) in (2, 3)):
        names = ", ".join(by_name) or "none declared"
        raise ContentError(
            path, _line(v, key), f"'{key}' is a body ({names}) or [x, y] / [x, y, z]"
        )
    holder = {"__lines__": {str(i): _line(v, key) for i in range(3)}}
    xyz = []
    for i, c in enumerate([*raw, 0][:3]):
        holder[str(i)] = c
        xyz.append(expr(holder, str(i)))
    return tuple(xyz)


def _visuals(path: Path, data: dict, bodies: list[Body], expr) -> tuple[Visual, ...]:
    """``visual:`` — the shapes of the 3D view: spheres and boxes at points, rods between
    them; a point is a body's name or ``[x, y]`` / ``[x, y, z]`` expressions."""
    items = data["visual"]
    if not isinstance(items, list):
        raise ContentError(path, _line(data, "visual"), "'visual' is a list of shapes")
    by_name = {b.name: b.position for b in bodies}
    out = []
    for k, v in enumerate(items):
        if not isinstance(v, dict):
            raise ContentError(path, _line(data, "visual"), "each visual is a mapping")
        unknown = sorted(set(v) - VISUAL_KEYS - {"__line__", "__lines__"})
        if unknown:
            known = ", ".join(sorted(VISUAL_KEYS))
            raise ContentError(
                path, _line(v, unknown[0]), f"unknown key {unknown[0]!r}; known: {known}"
            )
        kind = v.get("shape")
        if kind not in ("sphere", "box", "rod"):
            raise ContentError(path, _line(v, "shape"), "'shape' is sphere, box or rod")

        color = v.get("color")
        if isinstance(color, str) and re.fullmatch(r"#[0-9a-fA-F]{6}", color):
            color = tuple(int(color[i : i + 2], 16) for i in (1, 3, 5))
        elif isinstance(color, list) and len(color) == 3 and all(isinstance(c, int) for c in color):
            color = tuple(color)
        elif color is not None:
            raise ContentError(path, _line(v, "color"), "'color' is '#rrggbb' or [r, g, b]")
        name = str(v.get("name", f"{kind}{k + 1}"))
        if kind == "box":
            size = v.get("size")
            if not (isinstance(size, list) and len(size) == 3):
                raise ContentError(path, _line(v, "size"), "a box needs 'size': [dx, dy, dz]")
            holder = {
                "__lines__": {str(i): _line(v, "size") for i in range(3)},
                **{str(i): c for i, c in enumerate(size)},
            }
            sizes = tuple(expr(holder, str(i)) for i in range(3))
        else:
            sizes = (
                expr(v, "radius")
                if "radius" in v
                else sp.Float(0.05 if kind == "sphere" else 0.012),
            )
        if kind == "rod":
            out.append(
                Visual(
                    name,
                    kind,
                    sizes,
                    start=_point(path, v, "from", by_name, expr),
                    end=_point(path, v, "to", by_name, expr),
                    color=color,
                )
            )
        else:
            angle = expr(v, "angle") if "angle" in v else None
            out.append(
                Visual(
                    name,
                    kind,
                    sizes,
                    at=_point(path, v, "at", by_name, expr),
                    angle=angle,
                    color=color,
                )
            )
    return tuple(out)


KEYS = {
    "system": {
        "id",
        "title",
        "description",
        "coordinates",
        "parameters",
        "inputs",
        "kinetic",
        "potential",
        "power",
        "dissipation",
        "gravity",
        "up",
        "bodies",
        "visual",
        "camera",
    },
    "camera": {"position", "look_at", "fov"},
    "coordinate": {"name", "latex", "unit", "description", "initial"},
    "parameter": {"name", "latex", "default", "min", "max", "unit", "description", "positive"},
    "input": {"name", "latex", "unit", "description", "min", "max"},
    "body": {"name", "mass", "position", "angle", "inertia"},
}


def _camera(path: Path, data: dict) -> Camera:
    """``camera: {position: [x, y, z], look_at: [x, y, z], fov: 50}`` — metres in the
    system's coordinates (``up`` as declared), fov the vertical angle in degrees."""
    cam = data["camera"]
    if not isinstance(cam, dict):
        raise ContentError(
            path, _line(data, "camera"), "'camera' is {position: [x, y, z], look_at: …, fov: …}"
        )
    _known_keys(path, cam, "camera")

    def point(key: str) -> tuple[float, float, float]:
        v = cam[key]
        if not (
            isinstance(v, list)
            and len(v) == 3
            and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
            and all(abs(x) <= 1000 for x in v)
        ):
            raise ContentError(
                path, _line(cam, key), f"camera.{key} is a list of 3 numbers [x, y, z] (metres)"
            )
        return (float(v[0]), float(v[1]), float(v[2]))

    if "position" not in cam:
        raise ContentError(path, _line(cam), "camera.position is required: [x, y, z]")
    position = point("position")
    look_at = point("look_at") if "look_at" in cam else (0.0, 0.0, 0.0)
    if position == look_at:
        raise ContentError(
            path, _line(cam, "position"), "camera.position and camera.look_at are the same point"
        )
    fov = None
    if "fov" in cam:
        fov = cam["fov"]
        if isinstance(fov, bool) or not isinstance(fov, int | float) or not 1 <= fov <= 179:
            raise ContentError(
                path,
                _line(cam, "fov"),
                f"camera.fov is an angle in degrees in [1, 179], got {fov!r}",
            )
        fov = float(fov)
    return Camera(position, look_at, fov)


def _known_keys(path: Path, d: Any, what: str) -> None:
    """A typo (``potental:``) is an error naming the line, never silently ignored."""
    if not isinstance(d, dict):
        return
    unknown = sorted(k for k in d if not str(k).startswith("__") and k not in KEYS[what])
    if unknown:
        known = ", ".join(sorted(KEYS[what]))
        raise ContentError(
            path, _line(d, unknown[0]), f"unknown {what} key {unknown[0]!r}; known: {known}"
        )


def _build(path: Path, data: dict[str, Any]) -> SystemSpec:
    _known_keys(path, data, "system")
    for key, what in (
        ("coordinates", "coordinate"),
        ("parameters", "parameter"),
        ("inputs", "input"),
        ("bodies", "body"),
    ):
        for item in data.get(key) or []:
            _known_keys(path, item, what)
    sid = _req(path, data, "id")
    title = _req(path, data, "title")
    coords, params, inputs = [], [], []
    for c in _req(path, data, "coordinates", list):
        if not isinstance(c, dict):
            raise ContentError(path, _line(data, "coordinates"), "each coordinate is a mapping")
        coords.append(
            Coordinate(
                _req(path, c, "name"),
                str(c.get("latex", c["name"])),
                str(c.get("unit", "")),
                str(c.get("description", "")),
            )
        )
    for p in data.get("parameters", []) or []:
        if not isinstance(p, dict):
            raise ContentError(path, _line(data, "parameters"), "each parameter is a mapping")
        name = _req(path, p, "name")
        for key in ("default", "min", "max"):
            if key not in p:
                raise ContentError(
                    path,
                    _line(p),
                    f"parameter {name!r} needs '{key}' "
                    "(every parameter has a default and an allowed range)",
                )
        params.append(
            Parameter(
                name,
                str(p.get("latex", name)),
                _number(path, p, "default"),
                _number(path, p, "min"),
                _number(path, p, "max"),
                str(p.get("unit", "")),
                str(p.get("description", "")),
                bool(p.get("positive", False)),
            )
        )
    for i in data.get("inputs", []) or []:
        inputs.append(
            Input(
                _req(path, i, "name"),
                str(i.get("latex", i["name"])),
                str(i.get("unit", "")),
                str(i.get("description", "")),
                _number(path, i, "min", -INPUT_LIMIT),
                _number(path, i, "max", INPUT_LIMIT),
            )
        )
    names: dict[str, sp.Symbol] = {}
    for c in coords:
        names[c.name] = sp.Symbol(c.name)
        names[f"{c.name}_dot"] = sp.Symbol(f"{c.name}_dot")
    for x in (*params, *inputs):
        names[x.name] = sp.Symbol(x.name)
    # the time t may appear in every expression (a driven support: A cos(W t)); a name
    # declared as t is refused by the spec's own check
    parser = Parser({**names, TIME.name: TIME} if TIME.name not in names else names)

    def expr(d: dict, key: str):
        raw = d[key]
        if isinstance(raw, bool) or not isinstance(raw, str | int | float):
            raise ContentError(path, _line(d, key), f"'{key}' must be an expression")
        try:
            value = parser.parse(str(raw))
        except ParseError as exc:
            raise ContentError(path, _line(d, key), f"{key}: {exc}") from None
        if not isinstance(value, sp.Expr):
            raise ContentError(path, _line(d, key), f"'{key}' must be a scalar expression")
        return value

    kw: dict[str, Any] = {}
    if "kinetic" in data:
        kw["kinetic"] = expr(data, "kinetic")
    if "potential" in data:
        kw["potential"] = expr(data, "potential")
    if "power" in data:
        kw["power"] = expr(data, "power")
    if "dissipation" in data:
        kw["dissipation"] = expr(data, "dissipation")
    if "gravity" in data:
        kw["gravity"] = expr(data, "gravity")
    if "up" in data:
        up = data["up"]
        if not (isinstance(up, list) and len(up) == 3):
            raise ContentError(path, _line(data, "up"), "'up' is a list of 3 numbers")
        kw["up"] = tuple(float(u) for u in up)
    bodies = []
    for b in data.get("bodies", []) or []:
        pos = b.get("position")
        if not (isinstance(pos, list) and len(pos) in (2, 3)):
            raise ContentError(path, _line(b), "a body needs 'position': [x, y] or [x, y, z]")
        holder = {"__lines__": {str(k): _line(b, "position") for k in range(3)}}
        xyz = []
        for k, v in enumerate([*pos, 0][:3]):
            holder[str(k)] = v
            xyz.append(expr(holder, str(k)))
        rotation = inertia = None
        if "angle" in b:  # a planar rigid body turning about +z
            a = expr(b, "angle")
            rotation = sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])
            inertia = sp.diag(0, 0, expr(b, "inertia")) if "inertia" in b else None
        bodies.append(
            Body(
                str(b.get("name", f"body{len(bodies) + 1}")),
                expr(b, "mass"),
                tuple(xyz),
                rotation,
                inertia,
            )
        )
    if bodies:
        kw["bodies"] = tuple(bodies)
    initial = [c.get("initial", 0) for c in data["coordinates"]]
    if any(v != 0 for v in initial):
        for c in data["coordinates"]:
            if "initial" in c:
                _number(path, c, "initial")
        kw["initial_q"] = tuple(float(v) for v in initial)
    if data.get("visual"):
        kw["visual"] = _visuals(path, data, bodies, expr)
    if "camera" in data:
        kw["camera"] = _camera(path, data)
    try:
        spec = SystemSpec(
            id=sid,
            title=title,
            description=str(data.get("description", "")),
            coordinates=tuple(coords),
            parameters=tuple(params),
            inputs=tuple(inputs),
            source=str(path.name),
            **kw,
        )
        _time_in_drawing_only(path, data, spec)
        return spec
    except SpecError as exc:
        message = str(exc)
        named = any(w in message for w in ("dissipation", "input power"))
        raise ContentError(
            path, _line_of_mistake(data, message) if named else _line(data), message
        ) from None


def _time_in_drawing_only(path: Path, data: dict, spec: SystemSpec) -> None:
    """A visual that names the time t in a system whose physics does not: its 3D view
    takes t only where the model does (a system driven in time), so say so here, at the
    shape's line, rather than fail on every frame of the page."""
    if spec.time_dependent:
        return
    for k, v in enumerate(spec.visual):
        exprs = [*(v.at or ()), *(v.start or ()), *(v.end or ()), *v.size, v.angle]
        if any(TIME in getattr(e, "free_symbols", ()) for e in exprs if e is not None):
            raise ContentError(
                path,
                _line(data["visual"][k]) if isinstance(data["visual"][k], dict) else 1,
                f"visual {v.name!r} names the time t, but nothing of the system's physics "
                "does (its energies and bodies do not name t): the 3D view follows the "
                "model, so t may only move a shape of a system driven in time. Draw the "
                "shape in the coordinates of the system instead.",
            )


# --- finding the systems of a folder ------------------------------------------------------
def yaml_id(path: Path) -> str | None:
    """The top-level ``id:`` of a YAML file, read without parsing it."""
    try:
        for line in path.read_text(encoding="utf-8").splitlines():
            if line.startswith("id:"):
                return line.split(":", 1)[1].strip().strip("'\"") or None
    except (OSError, UnicodeDecodeError):
        return None
    return None


def find_system_files(folder: Path) -> list[Path]:
    """YAML files under ``folder`` that define a system (a top-level ``coordinates:``)."""
    out = []
    for f in sorted(folder.rglob("*.yaml")):
        try:
            text = f.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            continue
        if re.search(r"^coordinates:", text, re.M):
            out.append(f)
    return out
