"""kernel_cache: the cache directory's key covers every module of the fluid package that compiles kernels, so a
cached kernel never outlives a change to a callee it inlined."""

from __future__ import annotations

from pathlib import Path

from fluidbench.planning.fluid import kernel_cache

PACKAGE = Path(kernel_cache.__file__).parent


def test_every_kernel_module_of_the_package_is_in_the_key():
    compiling = {p.name for p in PACKAGE.glob("*.py") if "@nb.njit" in p.read_text(encoding="utf-8")
                 or "@numba.njit" in p.read_text(encoding="utf-8")}
    assert compiling >= {"superposition.py", "nd_field.py"}  # the scan sees the kernels
    assert compiling <= set(kernel_cache.KERNEL_MODULES)


def test_the_key_changes_with_a_kernel_source(tmp_path, monkeypatch):
    before = kernel_cache.kernel_source_hash()
    copy = tmp_path / "fluidbench" / "planning" / "fluid"  # its ../../world holds the exact checker, inside tmp_path
    copy.mkdir(parents=True)
    for name in kernel_cache.KERNEL_MODULES:
        target = copy / name
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes((PACKAGE / name).read_bytes())
    monkeypatch.setattr(kernel_cache, "__file__", str(copy / "kernel_cache.py"))
    assert kernel_cache.kernel_source_hash() == before
    (copy / "nd_pieces.py").write_bytes((PACKAGE / "nd_pieces.py").read_bytes() + b"\n# edited\n")
    assert kernel_cache.kernel_source_hash() != before
