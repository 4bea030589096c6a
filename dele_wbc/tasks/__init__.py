"""MuJoCo task scenes the stack is evaluated on (the door first)."""
