"""The one C extension: ``finite_screw.evaluators.numba._fastcall``, the compiled
evaluator's call path below numba's dispatcher (see the comment atop
``finite_screw/evaluators/numba/_fastcall.c``). It is optional: without a C
compiler the build goes on without it, and the evaluator calls its kernels
through numba's dispatcher instead (same numbers, slower small calls).
Everything else about the package is in pyproject.toml."""

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext


class BuildExt(build_ext):
    """Adds numpy's headers (a build requirement in pyproject.toml) when the extension is built."""

    def finalize_options(self):
        super().finalize_options()
        import numpy

        self.include_dirs.append(numpy.get_include())


setup(
    ext_modules=[Extension("finite_screw.evaluators.numba._fastcall", ["finite_screw/evaluators/numba/_fastcall.c"],
                           define_macros=[("NPY_NO_DEPRECATED_API", "NPY_1_7_API_VERSION")], optional=True)],
    cmdclass={"build_ext": BuildExt},
)
