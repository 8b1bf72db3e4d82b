# What the gait pattern interface knows of one registered pattern.

string pattern_name
# Fully qualified name of the node that registered it.
string node_name
# The FSM state ids the pattern declared (valid targets of force_state; 0 is always valid).
int32[] state_ids
# The arguments the pattern accepts.
ArgDeclaration[] args
# Limits on quantities derived from the arguments.
ArgConstraint[] constraints
# Current argument values as "name: value, ..." text.
string current_args
