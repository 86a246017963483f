"""The head description: defaults, validation, TOML round trip and its errors."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from powerhead.exceptions import HeadDescriptionError
from powerhead.robot import head_file
from powerhead.robot.head import PAPER_PHI, CollisionSizes, Head, Limits


def test_paper_head_defaults() -> None:
    h = Head()
    assert (h.a, h.b, h.e, h.l) == (0.25, 0.25, 0.4835, 0.10)
    assert h.limits.q_min == 0.4 and h.limits.q_max == 0.915
    assert math.degrees(h.limits.theta_i_min) == pytest.approx(-12.0, abs=1e-12)
    assert math.degrees(h.limits.theta_i_max) == pytest.approx(3.0, abs=1e-12)
    assert math.degrees(h.limits.alpha_max) == pytest.approx(45.0, abs=1e-12)
    assert math.degrees(h.limits.beta_max) == pytest.approx(90.0, abs=1e-12)
    assert h.limits.delta_min == 0.15 and h.limits.z_tool_max == 1.25
    assert [round(math.degrees(p), 9) for p in h.phi] == [-90.0, 30.0, 150.0]


def test_head_is_frozen() -> None:
    h = Head()
    with pytest.raises(dataclasses.FrozenInstanceError):
        h.a = 0.3  # type: ignore[misc]


def test_round_trip_exact(tmp_path: Path) -> None:
    h = Head(
        a=0.2375,
        b=0.26,
        e=0.51,
        l=0.12,
        name='my "head"',
        limits=Limits(theta_i_min=-0.2093, alpha_max=math.radians(40.0), q_max=0.95),
        collision=CollisionSizes(spindle_radius=0.07),
    )
    assert head_file.loads(head_file.dumps(h)) == h
    path = tmp_path / "h.toml"
    head_file.save(h, path)
    assert head_file.load(path) == h
    assert head_file.loads(head_file.dumps(Head())) == Head()
    assert head_file.loads(head_file.dumps(Head())).phi == PAPER_PHI


def _paper_text() -> str:
    return head_file.dumps(Head())


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("a = 0.25", "a = -0.25", "geometry.a"),
        ("b = 0.25", "b = 0.0", "geometry.b"),
        ("e = 0.4835", "e = nan", "geometry.e"),
        ("q_min = 0.4", "q_min = 0.95", "limits.q_min"),
        ("q_max = 0.915", "q_max = inf", "limits.q_max"),
        ("delta_min = 0.15", "delta_min = -1.0", "limits.delta_min"),
        ("l = 0.1", "l = 'x'", "geometry.l"),
        ("a = 0.25", "a = 0.25\nfoo = 1.0", "geometry.foo"),
        ("a = 0.25\n", "", "geometry.a"),
        ("theta_i_max_deg = 3.0", "theta_i_max_deg = -20.0", "limits.theta_i_min"),
        ("alpha_max_deg = 45.0", "alpha_max_deg = 95.0", "limits.alpha_max"),
        ("phi_deg = [-90.0, 30.0, 150.0]", "phi_deg = [-90.0, 30.0, 160.0]", "geometry.phi"),
        ("spindle_radius = 0.06", "spindle_radius = 0", "collision.spindle_radius"),
    ],
)
def test_bad_file_names_key(old: str, new: str, key: str) -> None:
    text = _paper_text()
    assert old in text
    with pytest.raises(HeadDescriptionError) as info:
        head_file.loads(text.replace(old, new, 1))
    assert info.value.key == key
    assert key in str(info.value)
    assert "\n" not in str(info.value)


def test_missing_table_and_unknown_top_level() -> None:
    text = _paper_text()
    with pytest.raises(HeadDescriptionError, match=r"collision"):
        head_file.loads(text.split("[collision]")[0])
    with pytest.raises(HeadDescriptionError, match=r"unknown key"):
        head_file.loads("extra = 1\n" + text)
    with pytest.raises(HeadDescriptionError, match=r"not valid TOML"):
        head_file.loads("[geometry\n")


def test_angle_given_twice_is_rejected() -> None:
    text = _paper_text().replace(
        "alpha_max_deg = 45.0", "alpha_max_deg = 45.0\nalpha_max_rad = 0.7"
    )
    with pytest.raises(HeadDescriptionError, match="not both"):
        head_file.loads(text)


def test_load_missing_file(tmp_path: Path) -> None:
    with pytest.raises(HeadDescriptionError, match="cannot be read"):
        head_file.load(tmp_path / "none.toml")


def test_save_is_atomic_on_failure(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "h.toml"
    head_file.save(Head(), path)
    before = path.read_text()

    def boom(self: Path, *args: object, **kwargs: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(Path, "write_text", boom)
    with pytest.raises(OSError, match="disk full"):
        head_file.save(Head(a=0.3, b=0.3), path)
    assert path.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["h.toml"]


def test_csv_columns_read_back_as_written() -> None:
    """The column-wise CSV writer: every cell reads back through the csv module as the value
    it was (floats to 15 digits, bools 1/0, text with commas, quotes and newlines quoted)."""
    import csv
    import io

    import numpy as np

    from powerhead.app.files.table_io import format_csv

    rng = np.random.default_rng(0)
    n = 400
    cols = {
        "f": rng.normal(size=n) * 10.0 ** rng.integers(-9, 9, n),
        "i": rng.integers(-5, 5, n),
        "b": rng.random(n) > 0.5,
        "s": np.array(["x,y", 'q"r', "", "a\nb", " s "] * (n // 5), dtype=object),
        "mixed": [1.5, "t", True, np.float64(2.0)] * (n // 4),
        "special": np.array([np.inf, -np.inf, np.nan, -0.0] * (n // 4)),
    }
    rows = list(csv.reader(io.StringIO(format_csv(cols))))
    assert rows[0] == list(cols) and len(rows) == n + 1
    got = list(zip(*rows[1:], strict=True))
    assert np.allclose(np.array(got[0], dtype=float), cols["f"], rtol=1e-14, atol=0.0)
    assert [int(x) for x in got[1]] == cols["i"].tolist()
    assert [x == "1" for x in got[2]] == cols["b"].tolist()
    assert list(got[3]) == cols["s"].tolist()
    assert list(got[4]) == ["1.5", "t", "1", "2"] * (n // 4)
    assert list(got[5]) == ["inf", "-inf", "nan", "-0"] * (n // 4)


@pytest.mark.parametrize("decimals", [0, 3, 6, 9, 12])
def test_csv_fixed_decimals_are_the_values_rounded(decimals: int) -> None:
    """The character-array path (every column integers, bools, text or floats with fixed
    decimals) writes each float as Python's %.{d}f would, within one unit of the last decimal
    (the scaling by 10^d rounds once more), trailing zeros and a bare point dropped; integers,
    bools, quoted text, NaN and infinities exactly; and it is the path taken. The compiled
    writer of large tables writes the same text."""
    import csv
    import io

    import numpy as np

    from powerhead.app.files import table_io
    from powerhead.app.files.table_io import format_csv

    rng = np.random.default_rng(decimals)
    n = 3000
    tiny = 10.0 ** -(decimals + 1)
    edge = [
        0.0,
        -0.0,
        tiny,
        -tiny,
        0.5,
        -0.5,
        1.0,
        -1.0,
        10.0,
        -100.0,
        999.5,
        np.nan,
        np.inf,
        -np.inf,
    ]
    f = np.concatenate([rng.normal(size=n) * 10.0 ** rng.integers(-decimals - 2, 6, n), edge])
    m = f.size
    cols = {
        "f": f,
        "i": rng.integers(-(10**12), 10**12, m),
        "b": rng.random(m) > 0.5,
        "s": np.array(["x,y", 'q"r', "a\nb", "θ₁ max", "inside"] * m)[:m],
    }
    assert table_io._column_chars(cols["f"], decimals) is not None  # the fast path is taken
    rows = list(csv.reader(io.StringIO(format_csv(cols, {"f": decimals}))))
    assert rows[0] == list(cols) and len(rows) == m + 1
    got = list(zip(*rows[1:], strict=True))
    for value, text in zip(f.tolist(), got[0], strict=True):
        if not np.isfinite(value):
            assert text == ("nan" if np.isnan(value) else "inf" if value > 0 else "-inf")
            continue
        assert text == text.strip() and not text.startswith("+")
        if "." in text:
            assert not text.endswith("0") and len(text.split(".")[1]) <= decimals
        assert text.lstrip("-")[:1] != "0" or text.lstrip("-") == "0" or text.lstrip("-")[1] == "."
        assert abs(float(text) - value) <= 10.0**-decimals * (0.5 + 1e-6) + 2e-16 * abs(value)
        assert text != "-0"
    assert [int(x) for x in got[1]] == cols["i"].tolist()
    assert [x == "1" for x in got[2]] == cols["b"].tolist()
    assert list(got[3]) == cols["s"].tolist()
    # The compiled writer (large tables, numba on) writes the same bytes.
    text = format_csv(cols, {"f": decimals})
    compiled = table_io._kernel_block(list(cols.values()), list(cols), {"f": decimals})
    assert compiled == text.split("\n", 1)[1]


def test_json_is_indented_when_small_and_compact_when_large(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Both read back as the same values; numpy arrays go over as lists, NaN and inf as null."""
    import json

    import numpy as np

    from powerhead.app.files import json_io

    data = {"a": np.array([1.0, np.nan, np.inf]), "b": np.arange(3), "c": np.array([True])}
    want = {"a": [1.0, None, None], "b": [0, 1, 2], "c": [True]}
    json_io.write_json(tmp_path / "small.json", data)
    monkeypatch.setattr(json_io, "INDENT_UP_TO", 10)
    json_io.write_json(tmp_path / "large.json", data)
    small, large = (tmp_path / "small.json").read_text(), (tmp_path / "large.json").read_text()
    assert json.loads(small) == json.loads(large) == want
    assert "\n  " in small and large.count("\n") == 1


def test_json_values_read_back_exactly_as_pythons_encoder_reads_them() -> None:
    """The compiled encoder: every double reads back bit for bit and as Python's json writes
    it; int keys become strings; numpy scalars, strided and float16 arrays go over as values;
    an object JSON cannot hold is refused."""
    import json

    import numpy as np

    from powerhead.app.files.json_io import dumps

    rng = np.random.default_rng(3)
    floats = np.concatenate([rng.normal(size=500) * 10.0 ** rng.integers(-30, 30, 500),
                             [5e-324, 1e-5, 1e16, 1e22, -0.0, 0.1, 2.0**-1074]])  # fmt: skip
    back = json.loads(dumps({"f": floats, 7: np.float64(0.5)}))
    assert back["f"] == [json.loads(json.dumps(float(v))) for v in floats]
    assert np.array_equal(np.array(back["f"]), floats) and back["7"] == 0.5
    odd = {"s": np.arange(10.0)[::3], "h": np.array([1.5, np.nan], dtype=np.float16),
           "b": np.bool_(False), "i": np.int32(-4)}  # fmt: skip
    assert json.loads(dumps(odd, indent=2)) == {
        "s": [0.0, 3.0, 6.0, 9.0], "h": [1.5, None], "b": False, "i": -4
    }  # fmt: skip
    with pytest.raises(TypeError, match="set"):
        dumps({"x": {1, 2}})
    with pytest.raises(ValueError, match="indent 4"):
        dumps({}, indent=4)
