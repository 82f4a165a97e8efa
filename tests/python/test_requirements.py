"""The lock file pins every package setup_venv.sh installs, and agrees with the top-level pins."""

import pathlib

PY = pathlib.Path(__file__).resolve().parents[2] / "python"


def pins(path):
    out = {}
    for line in (PY / path).read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, sep, version = line.partition("==")
            assert sep and version, f"{path}: '{line}' is not pinned with =="
            out[name.lower().replace("_", "-")] = version
    return out


def test_every_top_level_pin_is_in_the_lock_at_the_same_version():
    top, lock = pins("requirements.txt"), pins("requirements-lock.txt")
    assert len(lock) > len(top)
    differ = {n: (v, lock.get(n)) for n, v in top.items() if lock.get(n) != v}
    assert not differ, f"requirements.txt vs requirements-lock.txt: {differ}"
