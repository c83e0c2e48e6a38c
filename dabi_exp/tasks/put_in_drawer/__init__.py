"""The paper's Put-in-Drawer task: Table I's objects (``objects.py``); its sim lives in
``dabi_exp/source/sim`` and its config in ``conf/task/put_in_drawer.yaml``."""
