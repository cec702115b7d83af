"""Validation problems: raised inside model validators, reported as one line each.

A validator that finds a problem in a named sub-field raises :class:`FieldProblem`
carrying ``(sub_path, message, value)`` triples; :func:`format_validation_error` joins
those sub-paths to pydantic's location of the model, so every line of the final
:class:`ScenarioError` names the full field path, e.g.
``sensors[2].field_of_regard.range_km: expected a value > 0 (got -5.0)``.
"""

from __future__ import annotations

import difflib
import re
import typing
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ValidationError

from ssa.errors import InputError

#: marker for "no value to show" (a missing field)
NO_VALUE = object()


@dataclass(frozen=True)
class Problem:
    """One problem: dotted field path, what is wrong/expected, and the value given (repr, or None)."""

    path: str
    message: str
    value: str | None = None

    def __str__(self) -> str:
        head = f"{self.path}: {self.message}" if self.path else self.message
        return head if self.value is None else f"{head} (got {self.value})"


class ScenarioWarning(UserWarning):
    """A valid but questionable scenario setting (e.g. a likelihood with beta_ii <= 0.5)."""


class ScenarioError(InputError):
    """A scenario that cannot be read or is invalid; ``problems`` lists every problem found."""

    def __init__(self, header: str, problems: list[Problem] | None = None):
        self.header = header
        self.problems = list(problems or [])
        if self.problems:
            text = header + ":\n" + "\n".join(f"  {p}" for p in self.problems)
        else:
            text = header
        super().__init__(text)


class FieldProblem(ValueError):
    """Raised in a validator: problems at paths relative to the model being validated.

    Each problem is ``(sub_path, message, value)`` where ``sub_path`` is a tuple of keys
    and indices (empty for the model itself) and ``value`` is :data:`NO_VALUE` when
    there is nothing to show.
    """

    def __init__(self, *problems: tuple[tuple, str, Any]):
        self.problems = problems
        super().__init__("; ".join(f"{'.'.join(map(str, p))}: {m}" for p, m, _ in problems))


def problem(sub_path: str | tuple, message: str, value: Any = NO_VALUE) -> FieldProblem:
    """A :class:`FieldProblem` with one problem; ``sub_path`` "a_km" or ("matrix", 1)."""
    if isinstance(sub_path, str):
        sub_path = (sub_path,) if sub_path else ()
    return FieldProblem((sub_path, message, value))


def format_path(loc: tuple) -> str:
    """('sensors', 2, 'field_of_regard', 'range_km') -> 'sensors[2].field_of_regard.range_km'."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def format_value(value: Any, limit: int = 80) -> str | None:
    if value is NO_VALUE:
        return None
    try:
        text = repr(value)
    except RecursionError:
        return "(a value nested too deeply to show)"
    return text if len(text) <= limit else text[: limit - 3] + "..."


# --- locating models inside the schema (for "unknown key" hints) --------------------


def _unwrap_models(annotation) -> list[type[BaseModel]]:
    """Model classes reachable through Optional / list / Annotated / Union of an annotation."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    out: list[type[BaseModel]] = []
    for arg in typing.get_args(annotation):
        out.extend(_unwrap_models(arg))
    return out


def _tag_of(model: type[BaseModel]) -> str | None:
    field = model.model_fields.get("kind")
    if field is not None and typing.get_origin(field.annotation) is typing.Literal:
        args = typing.get_args(field.annotation)
        if len(args) == 1:
            return args[0]
    return None


def clean_loc(root: type[BaseModel], loc: tuple) -> tuple[tuple, type[BaseModel] | None]:
    """Drop discriminated-union tags from a pydantic loc; also return the model at the end.

    pydantic puts the tag of a tagged union ("space", "ground") into the location; the
    user's file has no such level, so it is removed from the path shown.
    """
    models: list[type[BaseModel]] = [root]
    out: list = []
    for part in loc:
        if isinstance(part, int):
            out.append(part)
            continue
        tagged = {_tag_of(m): m for m in models if _tag_of(m) is not None}
        if len(models) > 1 and part in tagged:
            models = [tagged[part]]
            continue
        nxt: list[type[BaseModel]] = []
        for m in models:
            field = m.model_fields.get(part)
            if field is not None:
                nxt.extend(_unwrap_models(field.annotation))
        out.append(part)
        models = nxt
    return tuple(out), (models[0] if len(models) == 1 else None)


def _model_at(root: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    return clean_loc(root, loc)[1]


_ORBIT_KEYS = {"a_km", "e", "omega_deg", "nu_deg", "M_deg", "min_perigee_alt_km"}

# --- pydantic error -> Problem --------------------------------------------------------

_MESSAGES = {
    "missing": "missing required field",
    "int_type": "expected an integer",
    "int_from_float": "expected an integer",
    "float_type": "expected a number",
    "string_type": "expected a string",
    "bool_type": "expected true or false",
    "list_type": "expected an array",
    "model_type": "expected a table",
    "model_attributes_type": "expected a table",
    "dict_type": "expected a table",
    "finite_number": "expected a finite number",
}


def _message(err: dict) -> str:
    kind = err["type"]
    ctx = err.get("ctx") or {}
    given = err.get("input")
    low = given.strip().lower() if isinstance(given, str) else None
    if kind in ("bool_type", "bool_parsing") and low in ("true", "false"):
        if given.strip() == low:  # a quoted "true" is text
            return f"expected true or false, not the text \"{given}\" (write {low} without quotes)"
        return f"expected true or false (TOML booleans are lowercase: {low})"
    if kind in _MESSAGES:
        return _MESSAGES[kind]
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}[kind]
        bound = next(iter(v for k, v in ctx.items() if k in ("gt", "ge", "lt", "le")))
        return f"expected a value {op} {bound}"
    if kind == "too_short":
        return f"expected at least {ctx.get('min_length')} item(s), found {ctx.get('actual_length')}"
    if kind == "too_long":
        return f"expected at most {ctx.get('max_length')} item(s), found {ctx.get('actual_length')}"
    if kind == "string_too_short":
        n = ctx.get("min_length")
        return "expected a non-empty text" if n == 1 else f"expected a text of at least {n} characters"
    if kind == "literal_error":
        expected = str(ctx.get("expected"))
        close = difflib.get_close_matches(given, re.findall(r"'([^']*)'", expected), n=1) \
            if isinstance(given, str) else []
        return f"expected one of {expected}" + (f" (did you mean {close[0]!r}?)" if close else "")
    if kind == "union_tag_invalid":
        return f"expected one of {ctx.get('expected_tags')}"
    msg = err["msg"]
    for prefix in ("Value error, ", "Assertion failed, "):
        if msg.startswith(prefix):
            msg = msg[len(prefix):]
    if msg.startswith("Input should be "):
        msg = "expected " + msg[len("Input should be "):]
    return msg


def problems_from_validation_error(root: type[BaseModel], exc: ValidationError) -> list[Problem]:
    """One :class:`Problem` per pydantic error, with paths as the user wrote them."""
    out: list[Problem] = []
    for err in exc.errors():
        loc, _ = clean_loc(root, tuple(err["loc"]))
        ctx = err.get("ctx") or {}
        inner = ctx.get("error")
        if isinstance(inner, FieldProblem):
            for sub, message, value in inner.problems:
                out.append(Problem(format_path(loc + tuple(sub)), message, format_value(value)))
            continue
        kind = err["type"]
        if kind == "extra_forbidden":
            parent = _model_at(root, tuple(err["loc"])[:-1])
            key = str(loc[-1])
            message = "unknown key"
            if parent is not None:
                allowed = sorted(parent.model_fields)
                tag = _tag_of(parent)
                where = f" of a {tag} sensor" if tag else ""
                close = difflib.get_close_matches(key, allowed, n=1)
                if tag == "ground" and key in _ORBIT_KEYS:
                    message = ("a ground sensor takes no orbital elements (it is fixed at longitude_deg, "
                               "altitude_km on the rotating Earth)")
                else:
                    message = f"unknown key{where}" + (f" (did you mean {close[0]!r}?)" if close else "")
                message += "; allowed keys: " + ", ".join(allowed)
            out.append(Problem(format_path(loc), message, format_value(err["input"])))
            continue
        if kind == "union_tag_not_found":
            out.append(Problem(format_path(loc + ("kind",)), "missing required field (expected 'space' or 'ground')"))
            continue
        if kind == "union_tag_invalid":
            out.append(Problem(format_path(loc + ("kind",)), _message(err), format_value(ctx.get("tag"))))
            continue
        value = NO_VALUE if kind == "missing" else err["input"]
        out.append(Problem(format_path(loc), _message(err), format_value(value)))
    return out
