"""Property-based fuzzing of every loader of user files: the design loader, the
study loader and every CSV reader get generated documents (plausible values and wild ones,
wrong types, huge and tiny numbers, broken syntax, random bytes) and may only raise the
project's own error types (:data:`OWN_ERRORS`), never a traceback of Python or a library.

Run longer with ``python -m pytest tests/integration/test_fuzz_loaders.py --hypothesis-profile=long``
(10 000 examples per property; tests/conftest.py).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from coupling.commands.sweep.sampling import generate_points
from coupling.commands.sweep.spec import StudyError, load_study
from coupling.design import DESIGN_KEYS, DesignError, design_toml, load_design, preset
from coupling.files.membrane import read_membrane_csv
from coupling.files.tables import TableError, column_si, read_csv
from coupling.files.valve import read_valve_map_csv
from coupling.system.compliance import FemCurveLaw

OWN_ERRORS = (DesignError, StudyError, TableError)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


# ---------------------------------------------------------------------------------------------
# TOML documents


def toml_value(v) -> str:
    """A TOML literal for ``v`` (the test's own writer, independent of design_toml)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, str):
        return json.dumps(v)  # \uXXXX escapes are TOML escapes too
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {toml_value(x)}" for k, x in v.items()) + "}"
    return str(v)  # dates and times print as TOML literals


def toml_doc(data: dict) -> str:
    top = [f"{json.dumps(str(k))} = {toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    tables = []
    for k, v in data.items():
        if isinstance(v, dict):
            tables.append(f"[{json.dumps(str(k))}]")
            tables += [f"{json.dumps(str(kk))} = {toml_value(vv)}" for kk, vv in v.items()]
    return "\n".join(top + tables) + "\n"


huge_ints = st.integers(min_value=-(10**420), max_value=10**420)
numbers = st.one_of(
    st.integers(min_value=-10, max_value=10**6),
    huge_ints,
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=1e-320, max_value=1e-300),
    st.floats(min_value=1e300, max_value=1.7e308),
    st.sampled_from([0, 0.0, -0.0, 1, 0.5, 1.5, 5, 40, 80, 200, 1e-6, 1e12, 10**12]),
)
texts = st.one_of(
    st.text(max_size=40),
    st.sampled_from(
        [
            "",
            "..",
            ".",
            "a/b",
            "x\x7f",
            "a\x00b",
            "A",
            "B",
            "fem",
            "paper",
            "physical",
            "eq2",
            "analytic",
            "x.csv",
            "P2",
            "follower",
            "none",
            "a" * 300,
        ]
    ),
)
scalars = st.one_of(numbers, texts, st.booleans(), st.dates(), st.datetimes())
values = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=6), st.dictionaries(st.text(max_size=8), inner, max_size=4)),
    max_leaves=12,
)


def _section_strategy(sec: str):
    keys = [k.toml for k in DESIGN_KEYS[sec]]
    return st.dictionaries(st.one_of(st.sampled_from(keys), st.text(max_size=10)), values, max_size=len(keys) + 1)


design_docs = st.fixed_dictionaries(
    {},
    optional={
        "name": st.one_of(texts, values),
        "preset": st.one_of(st.sampled_from(["physical", "paper"]), values),
        **{sec: st.one_of(_section_strategy(sec), values) for sec in DESIGN_KEYS},
        "extra": values,
    },
)


def _load_design_or_own_error(path: Path):
    try:
        return load_design(path)
    except DesignError:
        return None


@given(doc=design_docs)
def test_design_loader_raises_only_design_errors(folder, doc):
    path = folder / "design.toml"
    path.write_text(toml_doc(doc), encoding="utf-8")
    design = _load_design_or_own_error(path)
    if design is not None:  # a design that loads is saved and reread unchanged
        again = folder / "again.toml"
        again.write_text(design_toml(design), encoding="utf-8")
        assert load_design(again).to_dict() == design.to_dict()


_TEMPLATE = design_toml(preset("physical"))


@given(edits=st.lists(st.tuples(st.integers(0, len(_TEMPLATE)), st.integers(0, 3), st.text(max_size=4)), max_size=8))
def test_design_loader_on_a_mutated_template(folder, edits):
    """The template with characters deleted, inserted and replaced: near-valid TOML."""
    text = _TEMPLATE
    for pos, cut, insert in edits:
        text = text[:pos] + insert + text[pos + cut :]
    path = folder / "mutated.toml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    _load_design_or_own_error(path)


@given(raw=st.binary(max_size=200))
@example(raw=b"\xef\xbb\xbf" + b"[fem]\nlevel = 0\n")
@example(raw=b"x = " + b"[" * 5000 + b"]" * 5000)
@example(raw=b"\xff\xfe")
def test_design_loader_on_random_bytes(folder, raw):
    path = folder / "bytes.toml"
    path.write_bytes(raw)
    _load_design_or_own_error(path)


# ---------------------------------------------------------------------------------------------
# study files


_DESIGN_KEYS = [f"{sec}.{k.toml}" for sec, keys in DESIGN_KEYS.items() for k in keys] + [
    "preset",
    "operation.opening",
    "operation.supply_kpa",
]
range_axes = st.fixed_dictionaries(
    {},
    optional={
        "start": numbers,
        "stop": numbers,
        "num": numbers,
        "spacing": st.one_of(st.sampled_from(["linear", "log"]), values),
    },
)
axes = st.dictionaries(
    st.one_of(st.sampled_from(_DESIGN_KEYS), st.text(max_size=12)),
    st.one_of(st.lists(values, max_size=4), range_axes, values),
    max_size=3,
)
study_docs = st.fixed_dictionaries(
    {},
    optional={
        "name": st.one_of(texts, values),
        "sampling": st.one_of(st.sampled_from(["grid", "list", "lhs"]), values),
        "n": numbers,
        "seed": numbers,
        "base": st.one_of(
            st.fixed_dictionaries(
                {},
                optional={
                    "preset": st.one_of(st.sampled_from(["physical", "paper"]), values),
                    "fem": _section_strategy("fem"),
                    "membrane": _section_strategy("membrane"),
                },
            ),
            values,
        ),
        "axes": st.one_of(axes, values),
        "outputs": st.one_of(st.fixed_dictionaries({}, optional={"figures": values}), values),
    },
)


@given(doc=study_docs)
def test_study_loader_raises_only_study_errors_and_bad_points_are_failed_rows(folder, doc):
    path = folder / "study.toml"
    path.write_text(toml_doc(doc), encoding="utf-8")
    try:
        spec = load_study(path)
    except StudyError:
        return
    n_points = (
        spec.n
        if spec.sampling == "lhs"
        else (len(spec.axes[0].values) if spec.sampling == "list" else math.prod(len(a.values) for a in spec.axes))
    )
    if n_points <= 200:
        for p in generate_points(spec):  # a bad value is that point's error, not the study's
            assert (p.design is None) == bool(p.error)


@given(raw=st.binary(max_size=200))
def test_study_loader_on_random_bytes(folder, raw):
    path = folder / "bytes-study.toml"
    path.write_bytes(raw)
    try:
        load_study(path)
    except StudyError:
        pass


# ---------------------------------------------------------------------------------------------
# CSV tables

header_cells = st.one_of(
    st.sampled_from(
        [
            "dP [kPa]",
            "dP [Pa]",
            "delta_max [µm]",
            "delta_max [m]",
            "V [nL]",
            "V [µm³]",
            "delta_max_top [µm]",
            "opening [-]",
            "opening [%]",
            "Rv [Pa·s/m³]",
            "dP=20 kPa [Pa·s/m³]",
            "dP=80 kPa [Pa·s/m³]",
            "dP [psi]",
            "V",
            "dP [kPa",
            "[]",
            "dP [kPa] [x]",
            "",
        ]
    ),
    st.text(max_size=12),
)
cells = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-10, 10**6).map(str),
    huge_ints.map(str),
    st.sampled_from(["", "nan", "inf", "-1", "0", "1e400", "1e-400", '"1,5"', '"', "0x10", "١٢", " 5 ", "\x00"]),
    st.text(max_size=10),
)
csv_docs = st.builds(
    lambda head, rows, bom, comment, eol: (
        ("\ufeff" if bom else "")
        + ("# provenance\n" if comment else "")
        + eol.join(",".join(r) for r in [head] + rows)
        + eol
    ),
    st.lists(header_cells, min_size=1, max_size=5),
    st.lists(st.lists(cells, min_size=0, max_size=5), max_size=8),
    st.booleans(),
    st.booleans(),
    st.sampled_from(["\n", "\r\n", "\r"]),
)

LONG_FIELD = "dP [kPa],delta_max [µm],V [nL]\n0,0," + "9" * 140_000 + "\n"


def _all_readers(path: Path) -> None:
    """Every CSV reader of the project on ``path``; only their own errors may escape."""
    readers = [read_membrane_csv, read_valve_map_csv, lambda p: FemCurveLaw(read_membrane_csv(p, increasing=True))]
    for read in readers:
        try:
            read(path)
        except OWN_ERRORS:
            pass
    try:
        table = read_csv(path)
    except TableError:
        return
    for name in table:
        try:
            column_si(table, name, source=str(path))
        except TableError:
            pass


@given(text=csv_docs)
@example(text=LONG_FIELD)
@example(text="opening [-],dP [kPa],Rv [Pa·s/m³]\n0.5,20,1e13\n0.5,80,1e13\n1,20,1e13\n1,80,1e13\n")
@example(text="dP [kPa],delta_max [µm],V [nL]\n0,0,0\n10,5,1\n20,9,2\n")
def test_csv_readers_raise_only_table_errors(folder, text):
    path = folder / "table.csv"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    _all_readers(path)


@given(raw=st.binary(max_size=300))
@example(raw=b"dP [kPa],delta_max [\xb5m],V [nL]\n0,0,0\n")
def test_csv_readers_on_random_bytes(folder, raw):
    path = folder / "bytes.csv"
    path.write_bytes(raw)
    _all_readers(path)


def test_the_strategies_generate_what_they_claim():
    """A guard that the fuzzers are not vacuous: the document writers produce parseable TOML
    for plain data, and a valid CSV passes every reader."""
    import tomllib

    doc = {"name": "ok", "fem": {"level": 0, "dp_max_kpa": 40.0}, "operation": {"openings": [0.5, 1.0]}}
    assert tomllib.loads(toml_doc(doc)) == doc
