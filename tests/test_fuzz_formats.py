"""Fuzzing layer: mutated rulesets in every format give a result or a located message.

Each case starts from a built-in ruleset written in one format (YAML, FLL, FIS, FCL), applies a
few mutations that the hostile-input attack of issue 14 used (a number replaced by a huge, tiny,
non-finite or malformed one, a line deleted or repeated, a tab, a stray byte, a truncation, a
count or resolution made enormous), reads it in-process with the format's reader, and, when it
reads, compiles and evaluates it on the corners and the middle of the input ranges. The promise
checked is the README's "Under bad input":

- the reader returns a ruleset, or raises a :class:`~fuzzyrled.errors.RulesetError` whose every
  issue names the file (and, for the text formats, a line); no other exception escapes;
- compiling and evaluating a ruleset that read raises only the package's own errors, and an
  output is NaN only where a :class:`~fuzzyrled.errors.NonFiniteWarning` said why, or where the
  output's no-fire policy is ``nan``;
- ``fuzzyrled validate`` on such a file (stray bytes added: not always UTF-8) exits 0 or 1,
  never with a traceback, and a failure names the file.

Budget: hypothesis is derandomised (the same cases on every run, so CI gives the same answer
tomorrow) with an explicit ``max_examples`` per format and a per-case deadline; the inputs are a
few kB. The whole file takes well under a minute (``pytest --durations`` shows it). The peak
memory of the process is checked at the end (the readers' bounds keep it small).
"""

from __future__ import annotations

import re
import resource
import sys
import tempfile
import warnings
from collections.abc import Callable
from datetime import timedelta
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fuzzyrled
from fuzzyrled.errors import FuzzyError, NonFiniteWarning, RulesetError
from fuzzyrled.io import formats

FORMATS = ("yaml", "fll", "fis", "fcl")
BASES = ("tipper", "rled_avoidance", "sugeno_linear")
EXAMPLES = 200  # per test (and per format): about 15 s in all on a loaded 2-core machine
FUZZ = settings(
    max_examples=EXAMPLES,
    derandomize=True,  # a fixed sequence of cases: reproducible, the same in CI every day
    deadline=timedelta(seconds=5),  # a case that hangs or crawls fails, naming its input
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    database=None,
)

HOSTILE_NUMBERS = (
    "9" * 400,  # beyond every float
    "9" * 5000,  # beyond Python's int-from-text limit
    "999999999",  # a count that would allocate gigabytes
    "1e-3",
    "1e308",
    "-1.7e308",
    "nan",
    ".nan",
    "inf",
    "-inf",
    ".inf",
    "abc",
    "3.5",
    "-0",
    "0",
    "",
)
HOSTILE_TEXT = ("\t", "\x00", "\ufeff", "(*", "*)", "[", "]", "'", '"', ":", "%", "#", "\\", "é")
NUMBER = re.compile(r"(?<![\w.])[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")


@cache
def base_text(name: str, fmt: str) -> str:
    """A built-in ruleset written in ``fmt``."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return formats.dumps(fuzzyrled.load_builtin(name), fmt)


def replace_number(text: str, which: int, new: str) -> str:
    """Replace the ``which``-th number of ``text`` (modulo their count) by ``new``."""
    found = list(NUMBER.finditer(text))
    if not found:
        return text
    m = found[which % len(found)]
    return text[: m.start()] + new + text[m.end() :]


def edit_line(text: str, which: int, how: str) -> str:
    """Delete, repeat or truncate one line."""
    lines = text.splitlines(keepends=True)
    k = which % len(lines)
    if how == "delete":
        del lines[k]
    elif how == "repeat":
        lines.insert(k, lines[k])
    else:
        lines[k] = lines[k][: len(lines[k]) // 2] + "\n"
    return "".join(lines)


def insert(text: str, where: int, what: str) -> str:
    """Insert ``what`` at character ``where`` (modulo the length)."""
    k = where % (len(text) + 1)
    return text[:k] + what + text[k:]


Mutation = Callable[[str], str]
mutations = st.one_of(
    st.builds(
        lambda w, n: lambda t: replace_number(t, w, n),
        st.integers(0, 10_000),
        st.sampled_from(HOSTILE_NUMBERS),
    ),
    st.builds(
        lambda w, h: lambda t: edit_line(t, w, h),
        st.integers(0, 10_000),
        st.sampled_from(("delete", "repeat", "truncate")),
    ),
    st.builds(
        lambda w, s: lambda t: insert(t, w, s),
        st.integers(0, 100_000),
        st.sampled_from(HOSTILE_TEXT) | st.text(max_size=3),
    ),
    st.builds(lambda k: lambda t: t[: k % (len(t) + 1)], st.integers(0, 100_000)),
)


def probe_points(rs: fuzzyrled.Ruleset) -> dict[str, np.ndarray]:
    """The corners and the middle of the input ranges, beyond them too."""
    points = {}
    for name, var in rs.inputs.items():
        lo, hi = var.range
        points[name] = np.array([lo, hi, 0.5 * (lo + hi), lo - 1.0, hi + 1.0])
    return points


def check_case(text: str, fmt: str) -> None:
    """The promise of "Under bad input" for one text in one format."""
    filename = f"fuzz.{fmt}"
    try:
        rs = formats.loads(text, fmt, filename)
    except RulesetError as exc:
        assert exc.issues, "a RulesetError without issues"
        for issue in exc.issues:
            assert issue.file == filename, f"issue without the file name: {issue}"
            if fmt != "yaml" or issue.line is not None:  # YAML: a whole-document issue may
                assert issue.line is not None and issue.line >= 1, f"no line: {issue}"
        return
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            outputs = fuzzyrled.compile(rs)(probe_points(rs), allow_nan=True)
        except FuzzyError as exc:  # an input out of range, no rule fired with no_fire: error
            assert str(exc)
            return
    warned = any(issubclass(w.category, NonFiniteWarning) for w in caught)
    for name, value in outputs.items():
        if np.isnan(value).any() and rs.outputs[name].no_fire != "nan":
            assert warned, f"output {name} is NaN without a NonFiniteWarning:\n{text}"


def _mutated(fmt: str) -> st.SearchStrategy[str]:
    return st.builds(
        lambda base, muts: _apply(base_text(base, fmt), muts),
        st.sampled_from(BASES),
        st.lists(mutations, min_size=1, max_size=4),
    )


def _apply(text: str, muts: list[Mutation]) -> str:
    for mutate in muts:
        text = mutate(text)
    return text


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_mutated_ruleset_reads_or_fails_with_a_located_message(fmt: str) -> None:
    @FUZZ
    @given(text=_mutated(fmt))
    def run(text: str) -> None:
        check_case(text, fmt)

    run()


@FUZZ
@given(
    fmt=st.sampled_from(FORMATS),
    base=st.sampled_from(BASES),
    count=st.sampled_from(("999999999", "3000000", "9" * 5000, "-1", "abc", "3.5")),
)
def test_an_enormous_count_or_resolution_is_refused_before_it_is_used(
    fmt: str, base: str, count: str
) -> None:
    text = base_text(base, fmt)
    patterns = {
        "yaml": r"(resolution: )\d+",
        "fll": r"(Centroid )\d+|(NumMFs=)\d+",
        "fis": r"(NumMFs=)\d+",
        "fcl": r"(fuzzyrled resolution: )\d+",
    }
    text = re.sub(patterns[fmt], lambda m: (m.group(1) or m.group(2) or "") + count, text)
    check_case(text, fmt)


@FUZZ
@given(
    fmt=st.sampled_from(FORMATS),
    text=st.data(),
    noise=st.binary(max_size=4),
    where=st.integers(0, 100_000),
)
def test_validate_on_a_mutated_file_exits_0_or_1_with_no_traceback(
    fmt: str, text: st.DataObject, noise: bytes, where: int
) -> None:
    from typer.testing import CliRunner

    from cli.main import app

    raw = text.draw(_mutated(fmt)).encode("utf-8")
    k = where % (len(raw) + 1)
    raw = raw[:k] + noise + raw[k:]  # bytes that may not be UTF-8
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder, f"fuzz.{fmt}")
        path.write_bytes(raw)
        result = CliRunner().invoke(app, ["validate", str(path)])
    assert result.exit_code in (0, 1), result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), result.output
    if result.exit_code == 1:
        assert str(path) in result.stderr  # the message names the file


def test_the_fuzzing_kept_the_process_small() -> None:
    # ru_maxrss is in kB on Linux, bytes on macOS; the readers' bounds keep a case in megabytes
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    peak_mb = peak / 1024 if sys.platform != "darwin" else peak / 2**20
    assert peak_mb < 2000, f"peak memory {peak_mb:.0f} MB"
