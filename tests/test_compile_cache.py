"""The compile cache's trust rule: a library is loaded only if this package compiled it
(its digest recorded at compile time), from a private directory, as a regular file of the
user's that no one else may write. A planted library's constructor never runs."""

import os
import stat
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from conftest import one_line

from planner import cli
from planner.errors import CacheError
from planner.model import cache, codegen

REPO = Path(__file__).resolve().parents[1]
NAME = "trust_square"
PLANTED_C = r"""
#include <stdio.h>
__attribute__((constructor)) static void planted(void) {
  FILE* f = fopen("%s", "w");
  if (f) { fputs("the planted library ran\n", f); fclose(f); }
}
"""


def _square() -> ca.Function:
    x = ca.SX.sym("x", 2)
    return ca.Function(NAME, [x], [x * x])


def _compiled_elsewhere(cache_path: Path) -> Path:
    """Compile the library in another process (so this one never maps it) and return it."""
    script = (
        "import casadi as ca\nfrom planner.model.codegen import BatchFunction\n"
        f"x = ca.SX.sym('x', 2)\nBatchFunction(ca.Function('{NAME}', [x], [x * x]))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(REPO), "PLANNER_CACHE": str(cache_path)}
    subprocess.run([sys.executable, "-c", script], check=True, timeout=120, env=env)
    (lib,) = cache_path.glob(f"{NAME}_*.so")
    return lib


def _plant(lib: Path, marker: Path) -> None:
    """Replace ``lib`` by a harmless library whose constructor writes ``marker``."""
    src = lib.with_name("planted.c")
    src.write_text(PLANTED_C % marker)
    subprocess.run(["cc", "-shared", "-fPIC", str(src), "-o", str(lib)], check=True, timeout=60)
    src.unlink()


@pytest.fixture
def compiled(tmp_path, monkeypatch):
    path = tmp_path / "cache"
    monkeypatch.setenv("PLANNER_CACHE", str(path))
    return _compiled_elsewhere(path)


def test_the_cache_is_private_and_records_each_library_digest(compiled):
    """What this package writes passes its own rule: a 0700 directory, and each library
    with its SHA-256 beside it, neither writable by anyone else."""
    assert stat.S_IMODE(compiled.parent.stat().st_mode) == 0o700
    digest = compiled.with_name(compiled.name + ".sha256")
    assert digest.read_text().strip() == cache.file_digest(compiled)
    for path in (compiled, digest):
        assert not path.stat().st_mode & (stat.S_IWGRP | stat.S_IWOTH)
    y = codegen.BatchFunction(_square())(np.array([[2.0, -3.0]]))[0]
    assert np.array_equal(y, [[4.0, 9.0]])


@pytest.mark.parametrize("digest", ["kept", "planted too", "removed"])
def test_a_planted_library_is_refused_and_never_runs(compiled, tmp_path, digest):
    """A library of the expected name that this package did not compile (digest kept from
    the real one, or the attacker's own digest file removed) is refused in one line, and
    its constructor (a marker file) never runs."""
    marker = tmp_path / "marker"
    _plant(compiled, marker)
    digest_file = compiled.with_name(compiled.name + ".sha256")
    if digest == "removed":
        digest_file.unlink()
    if digest == "planted too":  # the digest file is the attacker's too, but its text is not the library's
        digest_file.write_text("0" * 64 + "\n")
    with pytest.raises(CacheError, match=rf"^{compiled}: the compile cache's library .*refused unloaded") as info:
        codegen.BatchFunction(_square())
    assert "\n" not in str(info.value)
    assert not marker.exists()


def test_a_symlinked_or_shared_entry_is_refused(compiled, tmp_path):
    """An entry that is a symlink (even to the real library), or that group or others may
    write, is refused before its digest is read."""
    real = tmp_path / "real.so"
    os.replace(compiled, real)
    compiled.symlink_to(real)
    with pytest.raises(CacheError, match=rf"^{compiled}: the compile cache's entry is a symlink"):
        codegen.BatchFunction(_square())
    compiled.unlink()
    os.replace(real, compiled)
    compiled.chmod(0o775)
    with pytest.raises(CacheError, match=rf"^{compiled}: .*expected a file of your own that no one else may write"):
        codegen.BatchFunction(_square())


def test_a_cache_others_may_write_is_refused_in_one_line(tmp_path, capsys, monkeypatch):
    """A PLANNER_CACHE writable by group or others (a shared /tmp directory) was used
    without a word; now every command that needs it stops with one line, exit 2."""
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    monkeypatch.setenv("PLANNER_CACHE", str(shared))
    code = cli.main(["solve", "ptp-3phase", "--planner", "joint-interp", "--quiet"])
    one_line(code, capsys.readouterr().err, f"PLANNER_CACHE {shared}: writable by group or others", "chmod go-w")
    assert list(shared.iterdir()) == []


def test_an_unusable_home_cache_does_not_name_an_unset_variable(tmp_path, capsys, monkeypatch):
    """With PLANNER_CACHE unset and no usable HOME, the line named PLANNER_CACHE anyway."""
    home = tmp_path / "home"
    home.write_text("a file, not a directory (a permission would not stop root)")
    monkeypatch.delenv("PLANNER_CACHE", raising=False)
    monkeypatch.setenv("HOME", str(home))
    code = cli.main(["solve", "ptp-3phase", "--planner", "joint-interp", "--quiet"])
    err = capsys.readouterr().err
    one_line(code, err, f"the compile cache {home / '.cache' / 'planner'} (set PLANNER_CACHE", "expected a writable")
    assert "error: PLANNER_CACHE" not in err


def test_a_full_disk_while_writing_an_entry_is_one_line(tmp_path, monkeypatch):
    """ENOSPC while writing the C source was an OSError traceback."""
    monkeypatch.setenv("PLANNER_CACHE", str(tmp_path / "cache"))

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(codegen.tempfile, "mkstemp", full)
    with pytest.raises(CacheError, match=r"cannot write the compile cache's entry \(No space left on device\)"):
        codegen.BatchFunction(_square())


def test_a_trusted_entry_without_its_symbol_is_one_line(compiled):
    """A library of ours that lacks the expected function was an AttributeError traceback."""
    other = compiled.with_name("other.c")
    other.write_text("int unrelated(void) { return 0; }\n")
    subprocess.run(["cc", "-shared", "-fPIC", str(other), "-o", str(compiled)], check=True, timeout=60)
    compiled.with_name(compiled.name + ".sha256").write_text(cache.file_digest(compiled))
    with pytest.raises(CacheError, match=rf"^{compiled}: the compile cache's entry cannot be loaded \(.*{NAME}_batch"):
        codegen.BatchFunction(_square())
