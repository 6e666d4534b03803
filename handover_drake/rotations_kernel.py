""":mod:`handover_drake.rotations`' functions compiled with Numba, for the kernels to call.

The same function objects, through :func:`~handover_drake.kernel_mode.kernel`: compiled (Numba
caches them under ``rotations.*`` in this package's ``__pycache__``), or, with
``HANDOVER_DRAKE_KERNELS=reference``, the plain functions themselves.  Python code calls
:mod:`handover_drake.rotations` directly: on Python floats the plain function is as fast as the
call into compiled code, and stays a plain function in both modes.
"""

from handover_drake import rotations
from handover_drake.kernel_mode import kernel

quaternion_multiply = kernel(rotations.quaternion_multiply)
quaternion_to_rotation = kernel(rotations.quaternion_to_rotation)
rotation_to_quaternion = kernel(rotations.rotation_to_quaternion)
rotation_error = kernel(rotations.rotation_error)
quaternion_to_rotation_vector = kernel(rotations.quaternion_to_rotation_vector)
rotation_vector_to_quaternion = kernel(rotations.rotation_vector_to_quaternion)
