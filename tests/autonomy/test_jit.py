"""The kernels' on-disk cache is keyed by every source they compile in (server/autonomy/jit.py)."""

from __future__ import annotations

import ast
import shutil
from pathlib import Path

import pytest

from server.autonomy import jit
from server.autonomy import settle_kernel as sk
from server.autonomy.planner import motion_kernel as mk

AUTONOMY = Path(jit.__file__).resolve().parent


def _module_file(module: str) -> Path:
    rel = module.removeprefix("server.autonomy.").replace(".", "/")
    return AUTONOMY / f"{rel}.py"


def _imported_autonomy_modules(path: Path) -> set[str]:
    """``server.autonomy.*`` modules a file imports at module level (``from a import b`` as a.b)."""
    found: set[str] = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("server.autonomy"):
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                found.add(sub if _module_file(sub).exists() else node.module)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("server.autonomy")}
    return found


def test_kernel_modules_are_every_file_with_njit_functions() -> None:
    with_njit = {
        "server.autonomy." + str(p.relative_to(AUTONOMY).with_suffix("")).replace("/", ".")
        for p in AUTONOMY.rglob("*.py")
        if "\n@numba.njit(" in p.read_text()
    }
    assert with_njit == set(jit.KERNEL_MODULES)


def test_kernel_sources_cover_the_kernels_and_what_they_import() -> None:
    sources = {AUTONOMY / rel for rel in jit.KERNEL_SOURCES}
    for module in jit.KERNEL_MODULES:
        path = _module_file(module)
        assert path in sources, module
        for dep in _imported_autonomy_modules(path) - {"server.autonomy.jit"}:
            assert _module_file(dep) in sources, f"{module} compiles in {dep}: add it to KERNEL_SOURCES"


@pytest.mark.parametrize("kernel", [sk.distance, mk.discretise])
def test_kernel_functions_use_the_dependency_aware_locator(kernel: object) -> None:
    locator = kernel._cache._impl._locator  # type: ignore[attr-defined]
    assert isinstance(locator, jit._LOCATORS)
    assert locator.get_source_stamp()[1] == jit.kernel_sources_digest()


def test_other_numba_functions_keep_numbas_locators() -> None:
    import numba

    @numba.njit(cache=True)
    def plain(x: float) -> float:
        return x + 1.0

    assert not isinstance(plain._cache._impl._locator, jit._LOCATORS)


def test_digest_changes_when_a_dependency_changes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    for rel in jit.KERNEL_SOURCES:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(AUTONOMY / rel, tmp_path / rel)
    monkeypatch.setattr(jit, "_AUTONOMY", tmp_path)
    before = jit.kernel_sources_digest()
    assert before == jit._DIGEST
    # a constant a kernel freezes into its loops (the keep-out record layout), changed alone
    dep = tmp_path / "keep_out_grid.py"
    dep.write_text(dep.read_text() + "\nKO_EXTRA = 1\n")
    assert jit.kernel_sources_digest() != before
