# One EPOS drive's error state, read by SDO (error register 0x1001, error history 0x1003).

# Leg driven, 1..6, and the drive's CANopen node id.
uint8 leg_id
uint8 node_id
# Error register 0x1001 and the classes its bits name.
uint8 error_register
string[] error_register_texts
# Error history 0x1003, newest first: EMCY codes and their texts.
uint16[] history
string[] history_texts
# Why the drive could not be read ('' when it answered).
string problem
