"""The one cache folder: where compiled model libraries and numba's cache live."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import tiltbench.cache as cache
from tiltbench.cache import cache_dir


def test_an_empty_variable_means_the_default_folder(monkeypatch):
    monkeypatch.setenv("TILTBENCH_CACHE", "")
    assert cache_dir() == Path.home() / ".cache" / "tiltbench"


def test_a_relative_folder_is_made_absolute(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("TILTBENCH_CACHE", "here")
    assert cache_dir() == tmp_path / "here"
    assert cache_dir().is_absolute()


def test_the_numba_folder_follows_the_sources(monkeypatch, tmp_path):
    monkeypatch.setenv("TILTBENCH_CACHE", str(tmp_path))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    cache.point_numba_here()
    first = os.environ["NUMBA_CACHE_DIR"]
    assert first == str(tmp_path / "numba" / cache.source_fingerprint())
    monkeypatch.setattr(cache, "source_fingerprint", lambda: "0" * 16)  # an edited source
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    cache.point_numba_here()
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "numba" / ("0" * 16)) != first


def test_a_numba_folder_the_user_set_is_kept(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    cache.point_numba_here()
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "mine")


def test_the_fingerprint_reads_the_package_sources():
    fp = cache.source_fingerprint()
    assert len(fp) == 16 and int(fp, 16) >= 0
    assert fp == cache.source_fingerprint()  # the same sources, the same folder


def test_numba_imported_first_still_caches_in_the_folder(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["TILTBENCH_CACHE"] = str(tmp_path)
    out = subprocess.run([sys.executable, "-c", "import numba, tiltbench.cache as c; "
                          "print(numba.config.CACHE_DIR == str(c.cache_dir() / 'numba' / "
                          "c.source_fingerprint()))"], env=env, check=True,
                         capture_output=True, text=True).stdout.strip()
    assert out == "True"
