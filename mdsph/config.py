"""Config loading: YAML file + ``--set dotted.key=value`` overrides, validated by pydantic.

Every config model derives from :class:`StrictModel` (unknown keys rejected). A file that
fails to parse or validate raises :class:`~mdsph.errors.ConfigError` whose message names
the file, the key path, the offending value and what is allowed -- the CLI prints it
without a traceback.
"""
from __future__ import annotations

import copy
import math
import re
import typing
from pathlib import Path
from typing import Any

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, PositiveFloat, ValidationError, field_validator, model_validator

from .errors import ConfigError


def _safe_name(v: str) -> str:
    from .safeio import check_safe_name

    return check_safe_name(v)


#: a name that becomes part of a file or HDF5 group name (no '/', '..', NUL, <= 100 chars)
SafeName = typing.Annotated[str, AfterValidator(_safe_name)]


def _allows_bool(annotation) -> bool:
    """Whether a field annotation accepts a YAML boolean (bool, Any, a Literal of bools)."""
    if annotation is bool or annotation is Any or annotation is typing.Any:
        return True
    origin = typing.get_origin(annotation)
    if origin is typing.Literal:
        return any(isinstance(a, bool) for a in typing.get_args(annotation))
    if origin is typing.Annotated:
        return _allows_bool(typing.get_args(annotation)[0])
    if origin is None:
        return annotation is object
    if origin in (dict,):
        args = typing.get_args(annotation)
        return _allows_bool(args[1]) if len(args) == 2 else True
    return any(_allows_bool(a) for a in typing.get_args(annotation))


def _has_bool(value, depth: int = 0) -> bool:
    if isinstance(value, bool):
        return True
    if isinstance(value, (list, tuple)) and depth < 3:
        return any(_has_bool(v, depth + 1) for v in value)
    return False


def check_unique_names(names: list[str], what: str) -> None:
    """Raise ValueError naming the repeated ones when ``names`` (of ``what``: "layer names",
    "body names", ...) are not unique (a validator helper)."""
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"{what} must be unique; repeated: {', '.join(dup)}")


class StrictModel(BaseModel):
    """Base of every config model: unknown keys are errors, values validated on assignment,
    every float finite (inf/nan rejected; ``allow_inf_nan=False``) and a YAML boolean never
    read as a number (``true`` is not 1)."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _no_bool_numbers(cls, data):
        if isinstance(data, dict):
            for name, field in cls.model_fields.items():
                key = field.alias or name
                if key in data and _has_bool(data[key]) and not _allows_bool(field.annotation):
                    # the marker lets format_validation_error put the key into the location
                    raise ValueError(f"[key {key}] a YAML boolean (true/false) where a number, string or "
                                     f"section is expected (true is not read as 1)")
        return data


class TimeWindow(StrictModel):
    """``end`` and ``outputs`` of a time-marching stage (shared by simulate and fdm)."""

    end: PositiveFloat = Field(description="end time [s]")
    outputs: list[float] = Field(default_factory=list, description="output times [s] (t = 0 and end are always written)")

    @field_validator("outputs")
    @classmethod
    def _sorted(cls, v):
        if any(t < 0 for t in v):
            raise ValueError("output times must be >= 0")
        return sorted(set(v))

    @model_validator(mode="after")
    def _within(self):
        late = [t for t in self.outputs if t > self.end * (1 + 1e-12)]
        if late:
            raise ValueError(f"output times {late} are after end = {self.end}")
        return self


# ----------------------------------------------------------------------------- loading
def _parse_value(text: str) -> Any:
    """Parse an override value as YAML (so 1e-3, true, [1, 2] and 'auto' all work)."""
    from .safeio import load_yaml_text

    if text == "":
        return ""
    try:
        return load_yaml_text(text, "--set value")
    except ConfigError as exc:
        if "malformed YAML" in str(exc):
            return text
        raise


def apply_override(data: dict, assignment: str, source: str = "--set") -> None:
    """Apply one ``a.b.0.c=value`` assignment to the nested dict/list ``data`` in place."""
    if "=" not in assignment:
        raise ConfigError(f"{source} {assignment!r}: expected dotted.key=value")
    key, _, raw = assignment.partition("=")
    parts = [p for p in key.strip().split(".") if p]
    if not parts:
        raise ConfigError(f"{source} {assignment!r}: empty key")
    node: Any = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            try:
                idx = int(part)
                node[idx]
            except (ValueError, IndexError):
                raise ConfigError(
                    f"{source} {assignment!r}: key '{'.'.join(parts[:i + 1])}' needs an index "
                    f"0..{len(node) - 1} into the list") from None
            if last:
                node[idx] = _parse_value(raw)
            else:
                node = node[idx]
        elif isinstance(node, dict):
            if last:
                node[part] = _parse_value(raw)
            else:
                if node.get(part) is None:
                    node[part] = {}
                node = node[part]
        else:
            raise ConfigError(
                f"{source} {assignment!r}: '{'.'.join(parts[:i])}' is a value, not a section")


def read_yaml(path: Path) -> dict:
    """The one loader of config files: a regular UTF-8 file, duplicate keys rejected, aliases
    bounded (see :mod:`mdsph.safeio`)."""
    from .safeio import load_yaml_text, read_input_text

    path = Path(path)
    text = read_input_text(path, ConfigError, what="config file")
    data = load_yaml_text(text, path)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping of keys, got {type(data).__name__}")
    return data


def _allowed_keys(model: type[BaseModel], loc: tuple) -> list[str] | None:
    """Walk ``model`` along ``loc`` (minus the last item) and list the allowed keys there."""
    current: Any = model
    for item in loc[:-1]:
        current = _descend(current, item)
        if current is None:
            return None
    if isinstance(current, type) and issubclass(current, BaseModel):
        return sorted(current.model_fields)
    return None


def _model_types(annotation) -> list:
    origin = typing.get_origin(annotation)
    if origin is None:
        return [annotation]
    out = []
    for arg in typing.get_args(annotation):
        out.extend(_model_types(arg))
    return out


def _descend(current, item):
    if isinstance(current, type) and issubclass(current, BaseModel):
        if isinstance(item, str) and item in current.model_fields:
            ann = current.model_fields[item].annotation
            models = [t for t in _model_types(ann) if isinstance(t, type) and issubclass(t, BaseModel)]
            return models[0] if len(models) == 1 else (ann if not models else models[0])
        # discriminated unions put the tag into the loc; skip it
        return current
    # list[...] / dict[...] annotations: an index or a key of the container
    models = [t for t in _model_types(current) if isinstance(t, type) and issubclass(t, BaseModel)]
    if models:
        if isinstance(item, str) and len(models) > 1:
            for m in models:
                if m.__name__ == item or item in getattr(m, "model_fields", {}):
                    return m
        return models[0]
    return None


def _clean_loc(model: type[BaseModel], loc: tuple) -> tuple:
    """Drop the tag pydantic puts into the location of a discriminated-union member
    (``force_field.reaxff.elements`` -> ``force_field.elements``): the user never writes it.
    Dict keys, list indices and the offending key itself are kept."""
    out: list = []
    current: Any = model
    union: list | None = None
    for pos, item in enumerate(loc):
        if union is not None:
            union_members, union = union, None
            if isinstance(item, str) and pos < len(loc) - 1:
                picked = [m for m in union_members if item in (getattr(m.model_fields.get("kind"), "default", None),
                                                               m.__name__, m.__name__.lower())]
                current = picked[0] if picked else None
                continue
            current = None
        out.append(item)
        if isinstance(current, tuple):          # inside list[...] / dict[...]: this item is an index/key
            current = current[1]
            continue
        if isinstance(current, type) and issubclass(current, BaseModel) and isinstance(item, str) \
                and item in current.model_fields:
            ann = current.model_fields[item].annotation
            members = [t for t in _model_types(ann) if isinstance(t, type) and issubclass(t, BaseModel)]
            inner = [typing.get_origin(t) for t in typing.get_args(ann)] + [typing.get_origin(ann)]
            if list in inner or dict in inner:
                current = ("container", members[0] if members else None)
            elif len(members) > 1:
                union, current = members, None
            else:
                current = members[0] if members else None
        else:
            current = None
    return tuple(out)


def _fmt_value(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def format_validation_error(path: Path | str, exc: ValidationError, model: type[BaseModel]) -> str:
    lines = [f"{path}: invalid config ({exc.error_count()} problem{'s' if exc.error_count() > 1 else ''})"]
    for err in exc.errors(include_url=False):
        loc = tuple(err["loc"])
        # drop union/tag bookkeeping entries pydantic inserts (e.g. 'function-after[...]')
        clean = _clean_loc(model, tuple(p for p in loc if not (isinstance(p, str) and ("[" in p or p.startswith("function-")))))
        key = ".".join(str(p) for p in clean) or "<top level>"
        etype = err["type"]
        if etype == "extra_forbidden":
            allowed = _allowed_keys(model, clean)
            allowed_txt = f"; allowed keys here: {', '.join(allowed)}" if allowed else ""
            lines.append(f"  - key '{key}': unknown key{allowed_txt}")
        elif etype == "missing":
            lines.append(f"  - key '{key}': required but missing")
        else:
            msg = err["msg"]
            if msg.startswith("Value error, "):
                msg = msg[len("Value error, "):]
            value = err.get("input")
            m = re.match(r"^\[key ([^\]]+)\] (.*)$", msg, re.S)
            if m:
                sub = m.group(1)
                value = value.get(sub) if isinstance(value, dict) else value
                key = f"{key}.{sub}" if key != "<top level>" else sub
                msg = m.group(2)
            lines.append(f"  - key '{key}': got {_fmt_value(value)}: {msg}")
    return "\n".join(lines)


def validate(model: type[BaseModel], data: dict, path: Path | str):
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(path, exc, model)) from None


def load_config(path: Path | str, model: type[BaseModel], overrides: list[str] | None = None):
    """Read, override and validate a config; resolve its input paths (:func:`resolve_input_paths`).
    Returns ``(model_instance, resolved_dict)``; the dict keeps the paths as written."""
    path = Path(path)
    data = read_yaml(path)
    data = copy.deepcopy(data)
    for ov in overrides or []:
        apply_override(data, ov, source=f"{path}: --set")
    cfg = validate(model, data, path)
    resolved = cfg.model_dump(mode="json")
    resolve_input_paths(cfg, path, [ov.partition("=")[0].strip() for ov in overrides or []])
    return cfg, resolved


# ------------------------------------------------------------------- the path rule
#: ``json_schema_extra`` of a field that names an input file or run directory
INPUT_PATH = {"path_rule": "relative to the config file"}


def InputPathField(default: Any = ..., *, description: str = "", bare_names: bool = False, **kw) -> Any:
    """A config field holding an input path (card, run directory, data file, base config).

    The one path rule of every stage: a relative path written in a config file is relative to
    that file's directory; one given on the command line (``--set key=path``) is relative to
    the working directory, like any shell argument. Absolute paths are kept.

    ``bare_names``: a value without a directory part that names no file there is kept as
    written, for the model to look up among files it ships (the ReaxFF parameter files of the
    lammps wheel: ``force_field.file: ffield.reax.lg``)."""
    extra = dict(INPUT_PATH, bare_names=True) if bare_names else INPUT_PATH
    rule = " (relative to the config file" + ("; a bare name not found there: a shipped file)" if bare_names else ")")
    return Field(default, description=(description + rule).strip(), json_schema_extra=extra, **kw)


def resolve_input_path(value: Path | str, config_path: Path | str | None, *, from_command_line: bool = False,
                       key: str = "") -> Path:
    """The path rule for one value (see :func:`InputPathField`).

    Legacy configs wrote paths relative to the working directory: a relative path that does not
    exist beside the config file but does from the working directory is still accepted, with a
    note naming the key, so old configs keep running while they are rewritten."""
    p = Path(value)
    if p.is_absolute() or config_path is None or from_command_line:
        return p if p.is_absolute() else Path.cwd() / p
    beside = Path(config_path).parent / p
    if not beside.exists() and p.exists():
        from .progress import console

        console.print(f"[yellow]note[/]: {config_path}: key '{key}': '{p}' is not beside the config file; using it "
                      f"relative to the working directory (legacy; write it relative to the config file: "
                      f"docs/architecture.md, the path rule)", highlight=False, soft_wrap=True)
        return Path.cwd() / p
    return beside if beside.is_absolute() else Path.cwd() / beside   # absolute: resolving again is a no-op


def resolve_input_paths(cfg: BaseModel, config_path: Path | str | None, override_keys: list[str] = ()) -> None:
    """Apply the path rule to every :func:`InputPathField` of ``cfg`` (nested models, lists and
    dicts of models included), in place."""
    keys = set(override_keys)

    def walk(node, prefix: str) -> None:
        if isinstance(node, BaseModel):
            for name, field in type(node).model_fields.items():
                value = getattr(node, name)
                key = f"{prefix}{name}"
                extra = field.json_schema_extra
                if isinstance(extra, dict) and extra.get("path_rule") and isinstance(value, (str, Path)):
                    cmd = any(key == k or key.startswith(k + ".") for k in keys)
                    new = resolve_input_path(value, config_path, from_command_line=cmd, key=key)
                    if extra.get("bare_names") and not new.exists() and Path(value).name == str(value):
                        continue            # a bare name of a shipped file: the model resolves it
                    object.__setattr__(node, name, new if isinstance(value, Path) else str(new))
                else:
                    walk(value, key + ".")
        elif isinstance(node, (list, tuple)):
            for i, v in enumerate(node):
                walk(v, f"{prefix}{i}.")
        elif isinstance(node, dict):
            for k, v in node.items():
                walk(v, f"{prefix}{k}.")

    walk(cfg, "")


# ------------------------------------------------------------------- documentation
def _type_name(annotation) -> str:
    text = getattr(annotation, "__name__", None) if typing.get_origin(annotation) is None else None
    if text:
        return text
    text = str(annotation).replace("typing.", "")
    # validators render with their memory address: keep only the function name (stable docs)
    return re.sub(r"<function (\w+) at 0x[0-9a-fA-F]+>", r"\1", text)


def describe_model(model: type[BaseModel], prefix: str = "", seen: set | None = None) -> list[str]:
    """Markdown rows ``| key | type | default | description |`` for every key, recursively."""
    seen = set() if seen is None else seen
    rows: list[str] = []
    for name, field in model.model_fields.items():
        key = f"{prefix}{name}"
        default = "required" if field.is_required() else _fmt_default(field)
        desc = (field.description or "").replace("|", "\\|").replace("\n", " ")
        rows.append(f"| `{key}` | `{_type_name(field.annotation)}` | {default} | {desc} |")
        for sub in _model_types(field.annotation):
            if isinstance(sub, type) and issubclass(sub, BaseModel) and sub not in seen:
                origin_is_list = "list" in str(field.annotation).lower()
                seen.add(sub)
                rows.extend(describe_model(sub, f"{key}{'[]' if origin_is_list else ''}.", seen))
                seen.discard(sub)
    return rows


def _fmt_default(field) -> str:
    if field.default_factory is not None:
        try:
            val = field.default_factory()
        except TypeError:
            return "(computed)"
    else:
        val = field.default
    if isinstance(val, BaseModel):
        return "(section defaults)"
    if isinstance(val, float) and math.isinf(val):
        return "inf"
    return f"`{val!r}`"


def model_reference(title: str, model: type[BaseModel]) -> str:
    head = [f"## {title}", "", f"Model `{model.__module__}.{model.__name__}`. Unknown keys are rejected.", "",
            "| key | type | default | description |", "|---|---|---|---|"]
    return "\n".join(head + describe_model(model)) + "\n"
