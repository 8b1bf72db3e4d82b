# The test bench's belt speed (thesis ch. 11): a set-point (belt/set_point, from bench_control) or
# what the belt runs at (belt/state: the simulated belt's own speed, or the belt drive's ramped
# set-point on the robot's bench, which has no encoder).
std_msgs/Header header
float64 speed   # [m/s], the belt's top surface moving towards the bench's rear (0 or more)
float64 duty    # the PWM duty written for it [0..1] (belt/state on the bench; 0 elsewhere)
bool stale      # belt/state: its set-point is silent and the belt is stopping
float64 travel  # belt/state: how far the belt has run since its node started [m] (the simulated
                # strip's own; on the bench the drive's integral of its ramped speed)
