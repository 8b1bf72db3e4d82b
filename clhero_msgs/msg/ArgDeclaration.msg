# One argument a gait pattern accepts through update_args (declared once in the pattern).

string TYPE_FLOAT = "float"
string TYPE_INT = "int"
string TYPE_BOOL = "bool"
string TYPE_CHOICE = "choice"
string TYPE_STRING = "string"

string name
# One of the TYPE_* constants.
string type
# Default value, as text in the args syntax.
string default_value
# Inclusive limits for float and int arguments; +-inf where unbounded.
float64 min_value
float64 max_value
# Allowed values for choice arguments.
string[] choices
# Unit of the value ("rad", "rad/s", "" for none).
string unit
string description
