"""The thesis' test bench for C-legged robots (ch. 11): a treadmill that keeps the walking robot
centred under motion capture, its belt drive, its log and the odometry trials of ch. 8 on it
(docs/test-bench.md)."""
