"""Warp kernels of wgripper, installed as ``wgripper.kernels``.

Each file holds one topic: ``@wp.func`` helpers, then ``@wp.kernel``s, then thin host launchers. Kernel
modules import Warp and NumPy only (no torch, trimesh or manifold3d), so they run unchanged on "cpu"
and "cuda:0".
"""
