"""Robot backends behind one interface (``base.Robot``): the MuJoCo desk and a real Franka."""
