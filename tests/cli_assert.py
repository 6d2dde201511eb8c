"""The one check of the CLI's bad-input contract, shared by every command's tests."""


def assert_bad_input(result, needle: str) -> None:
    """Exit code 2, nothing on stdout, exactly one line ``error: ...`` on stderr that contains
    ``needle`` (the field or flag), and no traceback anywhere."""
    assert result.exit_code == 2, (result.exit_code, result.output)
    assert result.stdout == ""
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    assert lines[0].startswith("error: ") and needle in lines[0], lines[0]
    assert "Traceback" not in result.output
