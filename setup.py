"""Build hook: the optional compiled kernels and the package list (everything else is in pyproject.toml).

``stiffrl._kernels`` is the float arithmetic of the 1 kHz loop in C, bit-identical to the Python
references it replaces (see stiffrl/_kernels.c). It is optional: without a C compiler the install
still succeeds and stiffrl runs the pure-Python references (``stiffrl bench`` says which).
-ffp-contract=off keeps the compiler from fusing a multiply and an add, which would change roundings.
"""

from setuptools import Extension, find_packages, setup

setup(
    # The task files live at the repository's top level (tasks/, the user's layout) and ship inside
    # the package as the data-only package stiffrl.tasks, so that `gym.make("stiffrl/PegInHole-v0")`
    # and `stiffrl validate peg` work from a wheel installed anywhere (importlib.resources).
    packages=[*find_packages(include=["stiffrl", "stiffrl.*"]), "stiffrl.tasks"],
    package_dir={"stiffrl.tasks": "tasks"},
    ext_modules=[
        Extension(
            "stiffrl._kernels",
            sources=["stiffrl/_kernels.c"],
            extra_compile_args=["-O2", "-ffp-contract=off", "-fno-fast-math"],
            optional=True,
        )
    ]
)
