# A limit on a quantity derived from a pattern's arguments (e.g. the aerial leg speed of a tripod
# gait, ground_velocity * (2*pi - ground_angle) / ground_angle <= the motor limit).

# Name of the derived quantity (shown in refusals).
string name
# Arithmetic expression over argument names: numbers, + - * / **, parentheses, pi, min(), max(), abs().
string expression
# Inclusive limits; +-inf where unbounded.
float64 min_value
float64 max_value
string unit
string description
