"""clhero_sim_control: simulated actuator interfaces (ideal kinematic legs now; MuJoCo next)."""
