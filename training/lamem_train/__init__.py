"""lamem_train: the training pipeline of LaMem-VLA (training/notebook/training-recipes-1-19.md).

The model itself is the reference in training/lamem_ref/ (the same modules
and state_dict keys the C++ engine loads); this package adds what training
needs around it: data, the unrolled vault loop, the diffusion loss, variant
switches, export, progress and loss curves.
"""
