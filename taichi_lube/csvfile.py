"""Reading the project's CSV inputs (gas pressure, geometry and temperature tables, tribometer
runs): the rows of a UTF-8 file without comment lines (``#``), with errors that name the input.

An input is a regular file within a size limit (``input_file``): a device, a FIFO or a folder
named as a table would otherwise hang the reader or fill the memory. Errors say what is wrong
with a file (its shape, the column it lacks) and never quote its content: a path key can name
any file the user can read, and the message may be shown where the file is not.
"""

from __future__ import annotations

import csv
import os
import stat

MAX_TABLE_BYTES = 64 * 2**20
"""The largest CSV input read (a 1 deg pressure trace is about 20 kB, a 145x81 table 300 kB)."""


def input_file(path, where, limit, error=ValueError):
    """``path`` checked as an input: it exists, is a regular file and holds at most ``limit``
    bytes; else ``error`` starting with ``where``."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise error(f"{where}: no such file") from None
    except OSError as exc:
        raise error(f"{where}: cannot be read ({exc.strerror})") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"{where}: is a folder; expected a file") from None
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{where}: not a regular file (a device, FIFO or socket); expected a file")
    if st.st_size > limit:
        raise error(f"{where}: {st.st_size / 2**20:.3g} MiB, over the {limit / 2**20:g} MiB an input may hold")
    return path


def read_rows(path, where, expected, error=ValueError):
    """The non-empty, non-comment rows of the CSV ``path`` (strings). Errors are ``error``s
    starting with ``where`` (the key or file named in the message); ``expected`` says what the
    file should hold."""
    input_file(path, where, MAX_TABLE_BYTES, error)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            return [r for r in csv.reader(f) if r and not r[0].lstrip().startswith("#")]
    except FileNotFoundError:
        raise error(f"{where}: no such file") from None
    except UnicodeDecodeError:
        raise error(f"{where}: not UTF-8 text (a binary file?); expected {expected}") from None
    except (OSError, csv.Error) as exc:
        raise error(f"{where}: cannot be read as a CSV ({exc})") from None
