"""Small data shipped with wgripper (installed as ``wgripper.assets``; read with importlib.resources)."""
