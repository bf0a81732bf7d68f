"""Drop-in replacements for other kinematics libraries' APIs.

``finite_screw.compat.pytorch_kinematics``: pytorch-kinematics' URDF chains
(``build_chain_from_urdf``, ``build_serial_chain_from_urdf``, ``Chain``,
``SerialChain``, ``Transform3d``) over the finite-screw model. Importing it
needs torch: ``pip install 'finite-screw[torch]'``. Nothing is imported here,
so ``import finite_screw.compat`` never needs torch.
"""
