"""Reading the project's CSV inputs (gas pressure, geometry and temperature tables, tribometer
runs): the rows of a UTF-8 file without comment lines (``#``), with errors that name the input."""

from __future__ import annotations

import csv


def read_rows(path, where, expected, error=ValueError):
    """The non-empty, non-comment rows of the CSV ``path`` (strings). Errors are ``error``s
    starting with ``where`` (the key or file named in the message); ``expected`` says what the
    file should hold."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            return [r for r in csv.reader(f) if r and not r[0].lstrip().startswith("#")]
    except FileNotFoundError:
        raise error(f"{where}: no such file") from None
    except UnicodeDecodeError:
        raise error(f"{where}: not UTF-8 text (a binary file?); expected {expected}") from None
    except (OSError, csv.Error) as exc:
        raise error(f"{where}: cannot be read as a CSV ({exc})") from None
