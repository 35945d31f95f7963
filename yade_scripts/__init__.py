"""Scripts run inside YADE's own Python (standard library, numpy and yade only), copied into each run folder.

The parts that need no YADE (``contract``, ``checkpoint``, ``run_state``, ``schedule``, ``stop_rule``,
``guards``, ``steady``, ``kinematics``, ``placement``, ``files``) are also imported by the host and the tests.
"""
