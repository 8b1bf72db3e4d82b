"""Pattern args as messages: ArgSpec <-> clhero_msgs/ArgDeclaration, ArgConstraint <-> ArgConstraint."""

from __future__ import annotations

import math

from clhero_msgs.msg import ArgConstraint as ArgConstraintMessage, ArgDeclaration

from .pattern_args import ArgConstraint, ArgSpec


def spec_to_declaration(spec: ArgSpec) -> ArgDeclaration:
    return ArgDeclaration(name=spec.name, type=spec.type, default_value=spec.format(spec.default),
                          min_value=float(spec.minimum), max_value=float(spec.maximum),
                          choices=list(spec.choices), unit=spec.unit, description=spec.description)


def declaration_to_spec(declaration: ArgDeclaration) -> ArgSpec:
    """Rebuild an ArgSpec; raises ValueError for an inconsistent declaration."""
    minimum = -math.inf if math.isnan(declaration.min_value) else declaration.min_value
    maximum = math.inf if math.isnan(declaration.max_value) else declaration.max_value
    return ArgSpec.from_text(declaration.name, declaration.type, declaration.default_value,
                             minimum=minimum, maximum=maximum, choices=tuple(declaration.choices),
                             unit=declaration.unit, description=declaration.description)


def constraint_to_message(constraint: ArgConstraint) -> ArgConstraintMessage:
    return ArgConstraintMessage(name=constraint.name, expression=constraint.expression,
                                min_value=float(constraint.minimum), max_value=float(constraint.maximum),
                                unit=constraint.unit, description=constraint.description)


def message_to_constraint(message: ArgConstraintMessage) -> ArgConstraint:
    """Rebuild an ArgConstraint; raises ValueError for a bad expression or limits."""
    minimum = -math.inf if math.isnan(message.min_value) else message.min_value
    maximum = math.inf if math.isnan(message.max_value) else message.max_value
    return ArgConstraint(message.name, message.expression, minimum, maximum, message.unit, message.description)
