"""Offline trace checking: formats, the CLI contract, and one-line errors on bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from hprl.cli import ltl_app
from hprl.ltl import load_spec
from hprl.monitors import Verdict
from hprl.monitors.trace import TraceError, check_trace, read_trace, run_letters

SPEC = str(Path(__file__).resolve().parent.parent / "specs" / "driving.ltl")
EXAMPLE = str(Path(SPEC).parent / "example_trace.csv")
runner = CliRunner()


def rows() -> list[dict[str, str]]:
    lines = Path(EXAMPLE).read_text().splitlines()
    header = lines[0].split(",")
    return [dict(zip(header, ln.split(","), strict=True)) for ln in lines[1:]]


def typed(row: dict[str, str]) -> dict[str, object]:
    spec = load_spec(SPEC)
    conv = {"bool": lambda s: s == "true", "int": int, "float": float, "enum": str}
    return {k: conv[spec.signals[k].type.kind](v) for k, v in row.items()}  # type: ignore[operator]


def test_example_trace_has_one_violation() -> None:
    report = check_trace(load_spec(SPEC), EXAMPLE)
    by_name = {r.property: r for r in report.results}
    assert by_name["red_light"].verdict is Verdict.VIOLATED
    assert by_name["red_light"].decided_at == 17
    assert [r.property for r in report.results if r.verdict is Verdict.VIOLATED] == ["red_light"]
    # the correct stop at the first red light is no violation
    assert check_trace(load_spec(SPEC), EXAMPLE).steps == 22


def test_formats_agree(tmp_path: Path) -> None:
    data = [typed(r) for r in rows()]
    jl = tmp_path / "t.jsonl"
    jl.write_text("".join(json.dumps(r) + "\n" for r in data))
    pqf = tmp_path / "t.parquet"
    pq.write_table(pa.Table.from_pylist(data), pqf)
    spec = load_spec(SPEC)
    expected = check_trace(spec, EXAMPLE).results
    assert check_trace(spec, jl).results == expected
    assert check_trace(spec, pqf).results == expected


def test_cli_human_and_json() -> None:
    res = runner.invoke(ltl_app, ["monitor", SPEC, EXAMPLE])
    assert res.exit_code == 1, res.output
    assert "red_light          violated   decided at step 17" in res.output
    assert "->      17  red" in res.output
    res = runner.invoke(ltl_app, ["monitor", SPEC, EXAMPLE, "--json"])
    objs = [json.loads(line) for line in res.output.splitlines()]
    assert objs[0] == {"property": "red_light", "verdict": "violated", "decided_at": 17}
    assert objs[1]["decided_at"] is None and set(objs[1]) == {"property", "verdict", "decided_at"}
    assert objs[-1]["summary"]["violated"] == 1 and objs[-1]["summary"]["steps"] == 22


@pytest.mark.parametrize(("blank_after", "line"), [(None, 19), (3, 20), (18, 20), (19, 19)])
def test_cli_names_step_and_line(tmp_path: Path, blank_after: int | None, line: int) -> None:
    lines = Path(EXAMPLE).read_text().splitlines()
    if blank_after is not None:
        lines.insert(blank_after, "")  # a blank line is no step, but it is a line
    trace = tmp_path / "t.csv"
    trace.write_text("\n".join(lines) + "\n")
    res = runner.invoke(ltl_app, ["monitor", SPEC, str(trace)])
    assert res.output.splitlines()[-1] == f"  red_light: step 17 is line {line} of {trace}"
    assert lines[line - 1].startswith("red,")
    rows_ = [json.dumps(typed(r)) for r in rows()]
    jl = tmp_path / "t.jsonl"
    jl.write_text("\n\n".join(rows_) + "\n")  # JSON Lines: no header, blank lines between
    res = runner.invoke(ltl_app, ["monitor", SPEC, str(jl)])
    assert res.output.splitlines()[-1] == f"  red_light: step 17 is line 35 of {jl}"


def test_cli_exit_0_without_violation(tmp_path: Path) -> None:
    good = tmp_path / "good.csv"
    good.write_text("\n".join(Path(EXAMPLE).read_text().splitlines()[:17]) + "\n")
    res = runner.invoke(ltl_app, ["monitor", SPEC, str(good)])
    assert res.exit_code == 0, res.output


def _csv_with(tmp_path: Path, line: int, column: str, value: str) -> Path:
    lines = Path(EXAMPLE).read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[line - 1].split(",")
    cells[header.index(column)] = value
    lines[line - 1] = ",".join(cells)
    out = tmp_path / "bad.csv"
    out.write_text("\n".join(lines) + "\n")
    return out


@pytest.mark.parametrize(
    "line,column,value,message",
    [
        (5, "light", "blue", "line 5 (step 3), column 'light': 'blue' is not one of {red, "),
        (7, "speed", "nan", "line 7 (step 5), column 'speed': NaN is not a value"),
        (3, "speed", "fast", "line 3 (step 1), column 'speed': expected float, got 'fast'"),
        (4, "lane_change", "maybe", "line 4 (step 2), column 'lane_change': expected bool"),
        (9, "priority_ego", "1.5", "line 9 (step 7), column 'priority_ego': expected int"),
        (3, "priority_ego", "99999999999999999999", "'99999999999999999999' is out of the int64"),
        (3, "priority_ego", "1_000", "column 'priority_ego': expected int, got '1_000'"),
        (3, "speed", "1_000", "column 'speed': expected float, got '1_000'"),
        (3, "speed", "0x10", "column 'speed': expected float, got '0x10'"),
        (3, "speed", "1e309", "'1e309' is out of the float range (write inf"),
        (3, "light", "r" * 10_000_000, "line 3 (step 1), column 'light': 'rrrrrrr"),
        (3, "speed", "1" * 2_000_000, "line 3 (step 1), column 'speed': '1111"),
        (6, "brake", "1.5", "line 6 (step 4), column 'brake': 1.5 is outside its declared "
                            "range [0.0, 1.0]"),
    ],
)
def test_bad_csv_cells(tmp_path: Path, line: int, column: str, value: str, message: str) -> None:
    bad = _csv_with(tmp_path, line, column, value)
    res = runner.invoke(ltl_app, ["monitor", SPEC, str(bad)])
    assert res.exit_code == 2
    assert res.output.strip().count("\n") == 0, res.output  # one line, nothing else printed
    assert str(bad) in res.output and message in res.output
    assert len(res.output) < 400


# whole files with something wrong, as bytes: (name, content, message)
HEADER = Path(EXAMPLE).read_bytes().split(b"\n")[0]
ROW = Path(EXAMPLE).read_bytes().split(b"\n")[1]
JSON_ROW = json.dumps(typed(rows()[0])).encode()
BAD_FILES = [
    ("dup.csv", HEADER + b",speed\n" + ROW + b",1.0\n", "duplicate column 'speed'"),
    ("hdr.csv", HEADER.replace(b"speed", b"sp\xffeed", 1) + b"\n" + ROW + b"\n",
     "line 1: not UTF-8 text (byte 0xff at column 9)"),
    ("cell.csv", HEADER + b"\n" + ROW + b"\n" + ROW.replace(b"green", b"gr\xffen") + b"\n",
     "line 3: not UTF-8 text (byte 0xff at column 3)"),
    ("blank.csv", HEADER + b"\n" + ROW + b"\n\n\n" + ROW.replace(b"green", b"blue") + b"\n",
     "line 5 (step 1), column 'light': 'blue'"),
    ("ragged.csv", HEADER + b"\n" + ROW + b"\n\n" + ROW + b",1\n", "line 4: unreadable CSV"),
    ("u.jsonl", JSON_ROW + b"\n" + JSON_ROW.replace(b"green", b"gr\xffen") + b"\n",
     "line 2 (step 1): not UTF-8 text (byte 0xff at column 14)"),
    ("big.jsonl", JSON_ROW + b"\n" + JSON_ROW.replace(b'"priority_ego": 0', b'"priority_ego": '
                                                      + b"1" + b"0" * 30) + b"\n",
     "line 2 (step 1), column 'priority_ego': integer 1000000000000000000000000000000 is out"),
    ("huge.jsonl", JSON_ROW.replace(b'"priority_ego": 0', b'"priority_ego": ' + b"9" * 5000),
     "line 1 (step 0): number '99999"),
    ("e309.jsonl", JSON_ROW.replace(b'"speed": 12.0', b'"speed": 1e309'),
     "line 1 (step 0): number '1e309' is out of range"),
    ("nan.jsonl", JSON_ROW.replace(b'"speed": 12.0', b'"speed": NaN'), "NaN is not a value"),
    ("nest.jsonl", JSON_ROW + b"\n" + b"[" * 100_000 + b"\n",
     "line 2 (step 1): expected a flat JSON object per line (more than 64 brackets)"),
    ("list.jsonl", b"[1, 2]\n", "line 1 (step 0): expected a JSON object per line"),
    ("dupkey.jsonl", JSON_ROW[:-1] + b', "speed": 3.0}\n', "duplicate column 'speed'"),
    ("nested.jsonl", JSON_ROW.replace(b'"speed": 12.0', b'"speed": {"a": 1}'),
     "column 'speed': expected float"),
]


@pytest.mark.parametrize(("fname", "content", "message"), BAD_FILES)
def test_bad_trace_files(tmp_path: Path, fname: str, content: bytes, message: str) -> None:
    path = tmp_path / fname
    path.write_bytes(content)
    res = runner.invoke(ltl_app, ["monitor", SPEC, str(path)])
    assert res.exit_code == 2, res.output
    assert res.output.count("\n") == 1 and res.output.startswith(f"{path}: "), res.output
    assert message in res.output


# the values a trace may hold beyond the obvious (docs/traces.md)
ACCEPTED = [("inf", float("inf")), ("-Infinity", float("-inf")), (" 12.5 ", 12.5),
            ("1e3", 1000.0), (".5", 0.5), ("7", 7.0)]


@pytest.mark.parametrize(("cell", "value"), ACCEPTED)
def test_accepted_float_cells(tmp_path: Path, cell: str, value: float) -> None:
    columns = read_trace(load_spec(SPEC), _csv_with(tmp_path, 3, "dist_lead", cell))
    assert columns["dist_lead"][1] == value


def test_bad_files(tmp_path: Path) -> None:
    spec = load_spec(SPEC)
    empty = tmp_path / "e.csv"
    empty.write_text("")
    header_only = tmp_path / "h.csv"
    header_only.write_text(Path(EXAMPLE).read_text().splitlines()[0] + "\n")
    missing = tmp_path / "m.csv"
    missing.write_text("\n".join(",".join(ln.split(",")[1:])
                                 for ln in Path(EXAMPLE).read_text().splitlines()) + "\n")
    for path, msg in [(empty, "empty"), (header_only, "no rows"),
                      (missing, "missing column 'light'"),
                      (tmp_path / "nope.csv", "cannot read"), (tmp_path / "x.txt", "unknown")]:
        with pytest.raises(TraceError, match=msg) as info:
            read_trace(spec, path)
        assert str(path) in str(info.value) and "\n" not in str(info.value)
    jl = tmp_path / "t.jsonl"
    good = typed(rows()[0])
    jl.write_text(json.dumps(good) + "\n" + json.dumps({**good, "speed": None}) + "\n")
    with pytest.raises(TraceError, match=r"line 2 \(step 1\), column 'speed': expected float"):
        read_trace(spec, jl)
    pqf = tmp_path / "t.parquet"
    data = [typed(r) for r in rows()]
    data[3]["light"] = "purple"
    pq.write_table(pa.Table.from_pylist(data), pqf)
    with pytest.raises(TraceError, match=r"row 3, column 'light': 'purple'"):
        read_trace(spec, pqf)


def test_vectorised_run_matches_stepping() -> None:
    from hprl.monitors import compile_monitor

    rng = np.random.default_rng(3)
    for text in ["G((!red & X red) -> X(!red Rbar stop))", "F(red & stop)", "G(red -> O stop)",
                 "G F red", "red U stop", "G(red -> X X X X X X X stop)"]:  # 129 states
        auto = compile_monitor(text).automaton
        for n in [0, 1, 15, 16, 17, 1000, 50_000]:
            p = rng.uniform(0.5, 1.0)
            red, stop = (rng.random(n) < p), (rng.random(n) < p)
            word = red.astype(np.int64) | (stop.astype(np.int64) << 1)
            word &= (1 << len(auto.atoms)) - 1
            s, decided = auto.initial, None
            for i, letter in enumerate(word.tolist()):
                s = auto.transitions[s][letter]
                if decided is None and auto.verdicts[s] is not Verdict.PENDING:
                    decided = i
            assert run_letters(auto, word) == (s, decided), (text, n)


def test_division_by_zero_names_the_step(tmp_path: Path) -> None:
    spec = tmp_path / "dz.ltl"
    spec.write_text(
        "signal a : float\nsignal b : float\ncontrol brake : float\n"
        "property p : G(a / b < 1.0 -> brake >= 0.5)\n"
    )
    trace = tmp_path / "dz.csv"
    trace.write_text("a,b,brake\n1.0,2.0,1.0\n1.0,4.0,1.0\n1.0,0.0,0.0\n")
    result = runner.invoke(ltl_app, ["monitor", str(spec), str(trace)])
    assert result.exit_code == 2
    assert f"{trace}: error: step 2: division by zero in a / b" in result.output


@pytest.mark.parametrize("name", ["d.csv", "d.jsonl", "d.parquet"])
def test_a_directory_is_not_a_trace(tmp_path: Path, name: str) -> None:
    (tmp_path / name).mkdir()
    with pytest.raises(TraceError, match=f"{name}: cannot read trace: Is a directory"):
        read_trace(load_spec(SPEC), tmp_path / name)


def test_parquet_long_enum_value_is_cut(tmp_path: Path) -> None:
    data = [typed(r) for r in rows()]
    data[2]["light"] = "x" * 1_000_000
    pqf = tmp_path / "t.parquet"
    pq.write_table(pa.Table.from_pylist(data), pqf)
    with pytest.raises(TraceError, match=r"row 2, column 'light': 'x+\.\.\.x+' is not") as info:
        read_trace(load_spec(SPEC), pqf)
    assert len(str(info.value)) < 300
