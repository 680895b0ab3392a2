"""A material from text.

The ``law:key=value`` spec of the command line and scenes, a material file's ``[material]`` table,
a table's metadata.
"""
from __future__ import annotations

from ..errors import InvalidInputError
from .law import MATERIALS, Material, law_factory, law_names


def parse_material(text: str) -> Material:
    """Return a material from its spec, ``NAME`` or ``NAME:key=value,...``.

    Return a material from its spec, ``NAME`` or ``NAME:key=value,...`` (values in Pa for
    moduli), e.g. ``mooney-rivlin:c1=8045,c2=5015`` or ``neo-hookean:c1=8045``. Raises
    InvalidInputError naming what is wrong.

    Examples
    --------
    >>> parse_material("gent:mu=16000,jm=40").describe()
    'Gent (mu = 16000 Pa, Jm = 40)'
    """
    name, _, rest = str(text).strip().partition(":")
    name = name.strip().lower()
    factory = law_factory(name, f"material {text!r}")
    params = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, value = item.partition("=")
        key = key.strip().lower()
        try:
            if not eq or "_" in value:  # float() takes 1_0000; a typo here is a modulus
                raise ValueError
            number = float(value)
        except ValueError:
            raise InvalidInputError(f"material {text!r}: {item!r} is not key=number") from None
        if key in params:
            raise InvalidInputError(f"material {text!r}: {key} given twice")
        params[key] = number
    return _build(factory, name, params, f"material {text!r}")


def _build(factory, name, params, what):
    unknown = sorted(set(params) - set(factory.spec_keys))
    if unknown:
        raise InvalidInputError(f"{what}: unknown parameter(s) {unknown} for {name} (its keys: "
                                f"{', '.join(factory.spec_keys)})")
    if not params and getattr(factory, "spec_defaults", None):
        params = dict(factory.spec_defaults)  # the bare name: the paper's Ecoflex 00-50
    try:
        return factory.from_spec(params)
    except InvalidInputError as exc:
        raise InvalidInputError(f"{what}: {exc}") from None


def material_from_mapping(table: dict, what: str = "[material]") -> Material:
    """Return a material from a mapping with ``law`` and the spec's keys.

    Return a material from a mapping with ``law`` and the spec's keys (the ``[material]`` table
    of a material file).
    """
    if not isinstance(table, dict):
        raise InvalidInputError(f"{what}: must be a table with law = \"...\" and its keys")
    params = dict(table)
    name = params.pop("law", None)
    if not isinstance(name, str):
        raise InvalidInputError(f"{what}: needs law = \"NAME\" (one of {', '.join(law_names())})")
    name = name.strip().lower()
    factory = law_factory(name, what)
    clean = {}
    for key, value in params.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InvalidInputError(f"{what}: {key} = {value!r} is not a number")
        clean[str(key).lower()] = float(value)
    return _build(factory, name, clean, what)


def read_material_file(path) -> Material:
    """Return the material of a TOML file's ``[material]`` table.

    Return the material of a TOML file's ``[material]`` table (``law = "gent"``, ``mu =
    16000.0``, ``jm = 40.0``: the spec's keys, moduli in Pa), as ``cli.py fit --out`` writes
    it.
    """
    import tomllib

    from ..io import TEXT_LIMIT, read_limited
    data = read_limited(path, TEXT_LIMIT, InvalidInputError, "material file")
    try:
        raw = tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise InvalidInputError(f"material file {str(path)!r}: not text ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InvalidInputError(f"material file {str(path)!r}: not TOML ({exc})") from None
    if "material" not in raw:
        raise InvalidInputError(f"material file {str(path)!r}: no [material] table")
    return material_from_mapping(raw["material"], f"material file {str(path)!r} [material]")


def material_toml(material: Material, comment: str = "") -> str:
    """Return the text of a material file for this material (read_material_file's form)."""
    name, _, rest = material.spec().partition(":")
    lines = [f"# {line}" for line in comment.splitlines()]
    lines += ["[material]", f'law = "{name}"']
    for item in rest.split(","):
        key, _, value = item.partition("=")
        lines.append(f"{key} = {float(value)!r}")
    return "\n".join(lines) + "\n"


def material_from_metadata(meta: dict) -> Material:
    """Return the material a table's membrane metadata describes.

    Return the material a table's membrane metadata describes (tables made before the ``law``
    key was recorded are Mooney-Rivlin).
    """
    name = meta.get("law")
    if name is None and meta.get("material") == "MooneyRivlin":
        name = "mooney-rivlin"
    if name not in MATERIALS:
        raise InvalidInputError(f"material {meta.get('material')!r} (law {name!r}): not a "
                                f"law this version knows ({', '.join(sorted(MATERIALS))})")
    return MATERIALS[name].from_metadata(meta)
