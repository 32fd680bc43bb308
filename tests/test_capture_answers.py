"""benchmarks/capture_answers.py: a capture equals itself and a changed answer is found."""

from __future__ import annotations

import numpy as np
from conftest import load_script

capture_answers = load_script("benchmarks/capture_answers.py")


def test_a_capture_is_reproducible_and_a_changed_answer_is_reported(tmp_path):
    files = [tmp_path / "a.npz", tmp_path / "b.npz"]
    for f in files:
        assert capture_answers.main(["capture", str(f), "--vehicles", "quadrotor",
                                     "--calls", "6"]) == 0
    assert capture_answers.main(["compare", *map(str, files)]) == 0
    with np.load(files[1]) as fb:
        changed = dict(fb)
    assert {"quadrotor/wls", "quadrotor/wls/status", "quadrotor/wls/batch"} <= set(changed)
    assert changed["quadrotor/wls"].shape == (6, 4 + 4 + 4 + 1)
    changed["quadrotor/wls"][2, 0] = np.nextafter(changed["quadrotor/wls"][2, 0], np.inf)
    changed["quadrotor/sqp/status"] = changed["quadrotor/sqp/status"].copy()
    changed["quadrotor/sqp/status"][0] = "changed"
    np.savez(files[1], **changed)
    assert capture_answers.main(["compare", *map(str, files)]) == 1
    with np.load(files[0]) as fa:
        assert capture_answers.compare(dict(fa), changed) == ["quadrotor/sqp/status",
                                                              "quadrotor/wls"]
