"""The one error type that normalkit raises for bad input, and the exit statuses every front end shares."""

from __future__ import annotations

#: Exit statuses (the CLI returns them; batches record them): success, some jobs of a batch failed, bad input
#: or usage (one line naming the file or option), an internal error (a bug). 128 + N: ended by signal N.
OK, PARTIAL, USAGE, INTERNAL = 0, 1, 2, 70


class NormalkitError(ValueError):
    """Bad input: the message names the file or parameter and what was wrong.

    ``option`` (the API name, ``min_z``) and ``file`` say which one as data, for front ends that show it their own
    way (the CLI as ``--min-z``, the studio as the field of a form)."""

    def __init__(self, message: str, *, option: str | None = None, file: str | None = None):
        super().__init__(message)
        if option is None and file is None:  # every message starts with what it names: "min_z: ...", "a.png: ..."
            option, file = named(message)
        self.option = option
        self.file = file

    def __reduce__(self):  # survives pickling to and from batch workers, fields included
        return (_rebuild, (str(self), self.option, self.file))


def named(message: str) -> tuple[str | None, str | None]:
    """(option, file) that a message names by its first words: an API name (``min_z: ...``), a flag
    (``--min-z: ...``, read as ``min_z``) or a file (``textures/a.png: ...``); (None, None) otherwise."""
    import re

    head = message.split(": ", 1)[0] if ": " in message else ""
    word = head[2:].replace("-", "_") if head.startswith("--") else head
    if re.fullmatch(r"[a-z][a-z0-9_]*", word):
        return word, None
    if re.fullmatch(r"\S*[/\\]\S*|\S+\.[A-Za-z0-9]{1,5}", head):
        return None, head
    return None, None


def _rebuild(message: str, option: str | None, file: str | None) -> NormalkitError:
    return NormalkitError(message, option=option, file=file)
