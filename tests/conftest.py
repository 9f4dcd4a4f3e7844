"""The test session's settings, made before anything imports NumPy.

NumPy's AVX-512 kernels are off (``NPY_DISABLE_CPU_FEATURES``, the names of
:data:`hr.envs.generate.NUMPY_KERNELS_OFF`), so that play data are generated in the test's own
process, where a monkeypatch reaches the generator, as on a machine without AVX-512. The test
of the generator's own workers (tests/test_generate.py) runs a process without this setting.
"""

import os

KERNELS_OFF = ("X86_V4", "AVX512_ICL", "AVX512_SPR", "AVX512F", "AVX512CD", "AVX512_KNL",
               "AVX512_KNM", "AVX512_SKX", "AVX512_CLX", "AVX512_CNL")
os.environ["NPY_DISABLE_CPU_FEATURES"] = " ".join(KERNELS_OFF)
