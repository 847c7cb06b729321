"""Build hook for the optional compiled kernels (everything else is in pyproject.toml).

``stiffrl._kernels`` is the float arithmetic of the 1 kHz loop in C, bit-identical to the Python
references it replaces (see stiffrl/_kernels.c). It is optional: without a C compiler the install
still succeeds and stiffrl runs the pure-Python references (``stiffrl bench`` says which).
-ffp-contract=off keeps the compiler from fusing a multiply and an add, which would change roundings.
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "stiffrl._kernels",
            sources=["stiffrl/_kernels.c"],
            extra_compile_args=["-O2", "-ffp-contract=off", "-fno-fast-math"],
            optional=True,
        )
    ]
)
