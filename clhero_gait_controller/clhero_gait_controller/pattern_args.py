"""Gait pattern arguments: the thesis' "name: value, name: value" syntax, declared and validated.

A pattern declares each argument once (type, default, range, unit). The gait pattern interface
validates every update_args against those declarations before anything changes, and the pattern
applies only validated values. Keys not named in an update keep their value (the original
reset them to defaults in some patterns and kept them in others).
"""

from __future__ import annotations

import ast
import math
import operator
import re
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Iterable, Mapping

from .response_codes import ControlAnswer

ARG_NAME_PATTERN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
ARG_TYPES = ("float", "int", "bool", "choice", "string")
_TRUE_WORDS = ("true", "1", "yes", "on")
_FALSE_WORDS = ("false", "0", "no", "off")
#: Longest args text accepted (a guard against garbage, not a design limit).
MAX_ARGS_TEXT_LENGTH = 4096


class ArgError(ValueError):
    """An args text or value was refused; code is the GaitPatternControl answer to give."""

    def __init__(self, code: ControlAnswer, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message


def parse_value(name: str, type: str, text: str, minimum: float = -math.inf, maximum: float = math.inf,
                choices: tuple[str, ...] = (), unit: str = "") -> Any:
    """Read a value of argument `name` of the given type; raise ArgError if unreadable or out of range."""
    text = text.strip()
    if type in ("float", "int"):
        try:
            value: Any = float(text) if type == "float" else int(text)
        except ValueError:
            raise ArgError(ControlAnswer.INVALID_ARG_VALUE,
                           f"{name}: {text!r} is not a valid {type}") from None
        if not math.isfinite(value):
            raise ArgError(ControlAnswer.INVALID_ARG_VALUE, f"{name}: {text!r} is not finite")
        if not minimum <= value <= maximum:
            raise ArgError(ControlAnswer.ARG_OUT_OF_RANGE,
                           f"{name}: {value} is outside [{minimum}, {maximum}] {unit}".rstrip())
        return value
    if type == "bool":
        lowered = text.lower()
        if lowered in _TRUE_WORDS:
            return True
        if lowered in _FALSE_WORDS:
            return False
        raise ArgError(ControlAnswer.INVALID_ARG_VALUE, f"{name}: {text!r} is not a boolean")
    if type == "choice":
        if text not in choices:
            raise ArgError(ControlAnswer.ARG_OUT_OF_RANGE,
                           f"{name}: {text!r} is not one of {', '.join(choices)}")
        return text
    if not text:
        raise ArgError(ControlAnswer.INVALID_ARG_VALUE, f"{name}: empty string")
    return text


@dataclass(frozen=True)
class ArgSpec:
    """Declaration of one pattern argument."""

    name: str
    type: str
    default: Any
    minimum: float = -math.inf
    maximum: float = math.inf
    choices: tuple[str, ...] = ()
    unit: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        if not ARG_NAME_PATTERN.match(self.name):
            raise ValueError(f"argument name {self.name!r} must match {ARG_NAME_PATTERN.pattern}")
        if self.type not in ARG_TYPES:
            raise ValueError(f"argument {self.name}: type must be one of {ARG_TYPES}, got {self.type!r}")
        if self.type == "choice" and not self.choices:
            raise ValueError(f"argument {self.name}: a choice argument needs choices")
        if self.minimum > self.maximum:
            raise ValueError(f"argument {self.name}: minimum {self.minimum} > maximum {self.maximum}")
        try:
            self.parse(self.format(self.default))
        except ArgError as error:
            raise ValueError(f"argument {self.name}: default {self.default!r} is invalid: {error}") from None

    @classmethod
    def from_text(cls, name: str, type: str, default_text: str, **limits: Any) -> "ArgSpec":
        """Build a declaration whose default is given in the args syntax (as in ArgDeclaration)."""
        if type not in ARG_TYPES:
            raise ValueError(f"argument {name}: type must be one of {ARG_TYPES}, got {type!r}")
        bounds = {key: limits[key] for key in ("minimum", "maximum", "choices", "unit") if key in limits}
        try:
            default = parse_value(name, type, default_text, **bounds)
        except ArgError as error:
            raise ValueError(f"argument {name}: default {default_text!r} is invalid: {error}") from None
        return cls(name, type, default, **limits)

    def parse(self, text: str) -> Any:
        """Read a value of this argument from text; raise ArgError if unreadable or out of range."""
        return parse_value(self.name, self.type, text, self.minimum, self.maximum, self.choices, self.unit)

    def format(self, value: Any) -> str:
        """Write a value in the args syntax (round-trips through parse)."""
        if self.type == "bool":
            return "true" if value else "false"
        if self.type == "float":
            return repr(float(value))
        return str(value)


_BINARY_OPERATORS: dict[type, Callable[[float, float], float]] = {
    ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
    ast.Pow: operator.pow}
_FUNCTIONS: dict[str, Callable[..., float]] = {"min": min, "max": max, "abs": abs}
_CONSTANTS = {"pi": math.pi}
#: Longest constraint expression accepted.
MAX_EXPRESSION_LENGTH = 256


@dataclass(frozen=True)
class ArgConstraint:
    """A limit on a quantity derived from the arguments, e.g. a tripod's aerial leg speed.

    The expression is arithmetic over argument names (numbers, + - * / **, parentheses, pi,
    min, max, abs); it is parsed when declared and evaluated on every start and update_args,
    so that the gait pattern interface refuses (CONSTRAINT_VIOLATED) what a pattern could not do.
    """

    name: str
    expression: str
    minimum: float = -math.inf
    maximum: float = math.inf
    unit: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        if not ARG_NAME_PATTERN.match(self.name):
            raise ValueError(f"constraint name {self.name!r} must match {ARG_NAME_PATTERN.pattern}")
        if len(self.expression) > MAX_EXPRESSION_LENGTH:
            raise ValueError(f"constraint {self.name}: expression longer than {MAX_EXPRESSION_LENGTH} characters")
        if self.minimum > self.maximum:
            raise ValueError(f"constraint {self.name}: minimum {self.minimum} > maximum {self.maximum}")
        try:
            tree = ast.parse(self.expression, mode="eval")
        except SyntaxError as error:
            raise ValueError(f"constraint {self.name}: {self.expression!r} is not an expression "
                             f"({error.msg})") from None
        self._check(tree.body)

    def _check(self, node: ast.AST) -> None:
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY_OPERATORS:
            self._check(node.left)
            self._check(node.right)
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            self._check(node.operand)
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in _FUNCTIONS \
                and not node.keywords and node.args:
            for argument in node.args:
                self._check(argument)
        elif isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
                and not isinstance(node.value, bool):
            pass
        elif isinstance(node, ast.Name):
            if not ARG_NAME_PATTERN.match(node.id):
                raise ValueError(f"constraint {self.name}: bad name {node.id!r}")
        else:
            raise ValueError(f"constraint {self.name}: {ast.dump(node)[:60]} is not allowed in an expression")

    @property
    def names(self) -> set[str]:
        """The argument names the expression reads."""
        tree = ast.parse(self.expression, mode="eval")
        return {node.id for node in ast.walk(tree) if isinstance(node, ast.Name)} - set(_CONSTANTS) - set(_FUNCTIONS)

    def evaluate(self, values: Mapping[str, Any]) -> float:
        def value_of(node: ast.AST) -> float:
            if isinstance(node, ast.BinOp):
                return _BINARY_OPERATORS[type(node.op)](value_of(node.left), value_of(node.right))
            if isinstance(node, ast.UnaryOp):
                operand = value_of(node.operand)
                return -operand if isinstance(node.op, ast.USub) else operand
            if isinstance(node, ast.Call):
                return _FUNCTIONS[node.func.id](*(value_of(argument) for argument in node.args))
            if isinstance(node, ast.Constant):
                return float(node.value)
            return float(_CONSTANTS[node.id] if node.id in _CONSTANTS else values[node.id])

        try:
            return float(value_of(ast.parse(self.expression, mode="eval").body))
        except (ZeroDivisionError, OverflowError, ValueError, TypeError):
            return math.nan

    def check(self, values: Mapping[str, Any]) -> None:
        """Raise ArgError(CONSTRAINT_VIOLATED) when the derived quantity is outside its limits."""
        value = self.evaluate(values)
        if not (math.isfinite(value) and self.minimum <= value <= self.maximum):
            raise ArgError(ControlAnswer.CONSTRAINT_VIOLATED,
                           f"{self.name} = {self.expression} = {value:.4g} {self.unit} would be outside "
                           f"[{self.minimum:g}, {self.maximum:g}] {self.unit}".replace("  ", " ").rstrip()
                           + (f" ({self.description})" if self.description else ""))


def split_args_text(text: str) -> dict[str, str]:
    """Split "name: value, name: value" into {name: value text}; raise ArgError on bad syntax.

    Whitespace around names and values is ignored; an empty text means no arguments. Values
    cannot contain commas or colons.
    """
    if not isinstance(text, str):
        raise ArgError(ControlAnswer.INVALID_ARGS_SYNTAX, "args must be text")
    if len(text) > MAX_ARGS_TEXT_LENGTH:
        raise ArgError(ControlAnswer.INVALID_ARGS_SYNTAX, f"args longer than {MAX_ARGS_TEXT_LENGTH} characters")
    if not text.strip():
        return {}
    pairs: dict[str, str] = {}
    for piece in text.split(","):
        if ":" not in piece:
            raise ArgError(ControlAnswer.INVALID_ARGS_SYNTAX,
                           f"{piece.strip()!r} is not 'name: value' (syntax: name1: value1, name2: value2)")
        name, value = (part.strip() for part in piece.split(":", 1))
        if not ARG_NAME_PATTERN.match(name):
            raise ArgError(ControlAnswer.INVALID_ARGS_SYNTAX, f"{name!r} is not a valid argument name")
        if not value or ":" in value:
            raise ArgError(ControlAnswer.INVALID_ARGS_SYNTAX, f"argument {name} has no single value")
        if name in pairs:
            raise ArgError(ControlAnswer.INVALID_ARGS_SYNTAX, f"argument {name} given twice")
        pairs[name] = value
    return pairs


@dataclass
class ArgSet:
    """The declared arguments of one pattern and their current values."""

    specs: dict[str, ArgSpec]
    values: dict[str, Any] = field(default_factory=dict)
    constraints: tuple[ArgConstraint, ...] = ()

    @classmethod
    def from_specs(cls, specs: Iterable[ArgSpec], constraints: Iterable[ArgConstraint] = ()) -> "ArgSet":
        spec_map: dict[str, ArgSpec] = {}
        for spec in specs:
            if spec.name in spec_map:
                raise ValueError(f"argument {spec.name} declared twice")
            spec_map[spec.name] = spec
        arg_set = cls(spec_map, {name: spec.default for name, spec in spec_map.items()}, tuple(constraints))
        for constraint in arg_set.constraints:
            unknown = constraint.names - set(spec_map)
            if unknown:
                raise ValueError(f"constraint {constraint.name} reads undeclared arguments {sorted(unknown)}")
            try:
                constraint.check(arg_set.values)
            except ArgError as error:
                raise ValueError(f"the default arguments violate a constraint: {error.message}") from None
        return arg_set

    def validate(self, text: str) -> dict[str, Any]:
        """Parse and check an update (each value, then the constraints on the result); change nothing."""
        parsed: dict[str, Any] = {}
        for name, value_text in split_args_text(text).items():
            spec = self.specs.get(name)
            if spec is None:
                known = ", ".join(self.specs) or "none"
                raise ArgError(ControlAnswer.UNKNOWN_ARG, f"unknown argument {name!r} (declared: {known})")
            parsed[name] = spec.parse(value_text)
        merged = {**self.values, **parsed}
        for constraint in self.constraints:
            constraint.check(merged)
        return parsed

    def apply(self, values: Mapping[str, Any]) -> None:
        """Store already validated values."""
        for name in values:
            if name not in self.specs:
                raise KeyError(name)
        self.values.update(values)

    def update(self, text: str) -> dict[str, Any]:
        """Validate then apply an update; return the values it set."""
        values = self.validate(text)
        self.apply(values)
        return values

    def with_defaults(self, text: str) -> "ArgSet":
        """This set with other defaults (args syntax, validated as an update): what a pattern
        registers and starts from when it is given a gait (clhero_core.gait_params)."""
        values = self.validate(text)
        specs = {name: replace(spec, default=values[name]) if name in values else spec
                 for name, spec in self.specs.items()}
        return ArgSet(specs, {**self.values, **values}, self.constraints)

    def format(self, values: Mapping[str, Any] | None = None) -> str:
        """The given values (default: all current values) in the args syntax."""
        shown = self.values if values is None else values
        return ", ".join(f"{name}: {self.specs[name].format(value)}" for name, value in shown.items())
