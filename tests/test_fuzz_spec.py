"""Hostile and malformed specs: exit code 0, 1 or 2, a message, never a traceback (start of #8)."""

from __future__ import annotations

from bearcert import examples
from bearcert.cli import main
from hypothesis import given, settings
from hypothesis import strategies as st

BASE = examples.text("paper-pyramid")
HOSTILE = [
    "__import__('os').system('true')",
    "1e999",
    "-0",
    "nan",
    "inf",
    "'x'",
    "[1, 2, 3, 4]",
    "{ a = 1 }",
    "true",
    '"' + "A" * 5000 + '"',
    "99999999999999999999999999",
    "1e-320",
    "[nan, 0, 0]",
    "[]",
    '"t**999"',
]


@settings(max_examples=150)
@given(
    cut=st.integers(0, len(BASE)), junk=st.sampled_from(HOSTILE), where=st.integers(0, len(BASE))
)
def test_hostile_specs_never_traceback(tmp_path_factory, cut: int, junk: str, where: int) -> None:
    texts = [BASE[:cut], BASE[:where] + junk + BASE[where:]]
    for k, line in enumerate(BASE.splitlines()):
        if "=" in line and k % 3 == where % 3:
            key = line.split("=")[0]
            texts.append(BASE.replace(line, f"{key}= {junk}", 1))
            break
    folder = tmp_path_factory.mktemp("fuzz")
    for n, text in enumerate(texts):
        p = folder / f"s{n}.toml"
        p.write_text(text)
        import contextlib
        import io

        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            rc = main(["check", str(p)])
        assert rc in (0, 1, 2), (rc, err.getvalue(), text[:200])
        assert "Traceback" not in err.getvalue()
        if rc == 2:
            assert err.getvalue().startswith("bearcert: invalid input: ")


def test_expression_injection_is_rejected(tmp_path, capsys) -> None:
    text = examples.text("orbit-expr").replace(
        '"cos(t)", "sin(t)", "0.3"', '"__import__(\'os\').system(\'touch /tmp/pwned\')", "0", "0"'
    )
    p = tmp_path / "x.toml"
    p.write_text(text)
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err
    assert "agent[2].trajectory[0]" in err and "unexpected character" in err
    p.write_text(text.replace("\"__import__('os').system('touch /tmp/pwned')\"", '"__import__(t)"'))
    assert main(["check", str(p)]) == 2
    assert "unknown name '__import__'" in capsys.readouterr().err
