"""Articulated parts shared by the tasks' appliances, as MjSpec builders.

Each part is a frozen ``*Params`` dataclass (units and ranges in its docstring;
a task's config carries the randomised values) and an ``add_*`` function that
adds it to an ``MjSpec``. ``hinge``: a hinged leaf's joint and its closer.
"""
