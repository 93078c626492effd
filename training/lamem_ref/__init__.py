"""lamem_ref: the PyTorch reference of LaMem-VLA that the C++ engine matches.

Modules mirror the C++ libraries one to one (same state_dict keys, same
arithmetic order where it matters); see docs/MODEL.md.
"""
