"""The one cache folder: where compiled model libraries and numba's cache live."""

from __future__ import annotations

from pathlib import Path

from tiltbench.cache import cache_dir


def test_an_empty_variable_means_the_default_folder(monkeypatch):
    monkeypatch.setenv("TILTBENCH_CACHE", "")
    assert cache_dir() == Path.home() / ".cache" / "tiltbench"


def test_a_relative_folder_is_made_absolute(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("TILTBENCH_CACHE", "here")
    assert cache_dir() == tmp_path / "here"
    assert cache_dir().is_absolute()
