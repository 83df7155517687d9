"""Where a problem of a channel map sits, for its error: the config file's line of the channel's
key (or the command-line flag that set it), the ``SG_`` line of a DBC, and the database's
closest names for one it lacks."""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from difflib import get_close_matches
from pathlib import Path
from typing import TYPE_CHECKING

from mad_data.core.errors import ConfigError, InputError, read_text

if TYPE_CHECKING:  # pydantic's model, for the hints only: importing ingest stays light
    from mad_data.core.options.can import ChannelMap


def toml_line_of(text: str, loc) -> int | None:
    """:func:`mad_data.core.files.toml_line_of`, imported when an error needs a line."""
    from mad_data.core.files import toml_line_of as line_of

    return line_of(text, loc)


def closest_signals(database, name: str, count: int = 3) -> list[str]:
    """The ``MESSAGE.SIGNAL`` names of ``database`` closest to ``name`` (difflib), best first: the
    message's own signals when the message exists, else every signal of the database."""
    message_name, _, signal_name = name.partition(".")
    names = {m.name: m for m in database.messages}
    if message_name in names:
        signals = [s.name for s in names[message_name].signals]
        return [f"{message_name}.{s}" for s in get_close_matches(signal_name, signals, n=count, cutoff=0.4)]
    every = [f"{m.name}.{s.name}" for m in database.messages for s in m.signals]
    found = get_close_matches(name, every, n=count, cutoff=0.4)
    by_message = [
        f"{m}.{s.name}" for m in get_close_matches(message_name, list(names), n=count) for s in names[m].signals
    ]
    return list(dict.fromkeys(found + by_message))[:count]


def unknown_signal(database, spec: ChannelMap, database_path: Path, config_file: Path | None, loc) -> InputError:
    field = ".".join(loc)
    message = {m.name: m for m in database.messages}.get(spec.message)
    if message is None:
        problem = f"no message {spec.message!r} in {Path(database_path).name}"
    else:
        problem = f"message {spec.message} has no signal {spec.signal_name!r}"
    close = closest_signals(database, spec.signal)
    problem += f"; closest: {', '.join(close)}" if close else "; `mad-data inspect LOG --dbc DBC` lists its names"
    if config_file is None:
        return InputError(database_path, f"{problem} (from {field})")
    line = None
    with contextlib.suppress(OSError, InputError):
        line = toml_line_of(read_text(config_file), loc)
    return InputError(config_file, problem, line=line, field=field)


def check_fits(database_path: Path, message, signal) -> None:
    """An InputError (with the ``SG_`` line of a DBC) for a mapped signal that does not fit in
    its message: cantools' lenient load lets ``3|64@0+`` in an 8-byte message through."""
    bits = 8 * int(message.length)
    length, start = int(signal.length), int(signal.start)
    if signal.byte_order == "big_endian":
        last = (start // 8) * 8 + (7 - start % 8) + length - 1  # bits counted from the first byte's MSB
    else:
        last = start + length - 1
    if 1 <= length <= 64 and last < bits:
        return
    line = _sg_line(database_path, message, signal)
    order = "big-endian" if signal.byte_order == "big_endian" else "little-endian"
    raise InputError(
        database_path,
        f"signal {message.name}.{signal.name} ({order}, start bit {start}, {length} bits) "
        f"does not fit in the message's {message.length} bytes",
        line=line,
        field=f"SG_ {signal.name}",
    )


def _sg_line(database_path: Path, message, signal) -> int | None:
    """The line of ``signal``'s ``SG_`` in ``message`` of a DBC (none for other formats)."""
    from mad_data.can.database_checks import signal_line

    return signal_line(Path(database_path), message.name, signal.name)


def check_plan(database_path: Path, message, signal) -> None:
    """An InputError (with the ``SG_`` line of a DBC) for a mapped signal no decoding plan can
    serve (a negative start bit, a float of neither 32 nor 64 bits, a scale that overflows): the
    database loaded with a warning about it, but a channel cannot come from it."""
    from mad_data.can.decode import plan_problem

    problem = plan_problem(signal)
    if problem:
        raise InputError(
            database_path,
            f"message {message.name}, signal {signal.name}: {problem}",
            line=_sg_line(database_path, message, signal),
        )


@dataclass(frozen=True)
class UnitSource:
    """Where a channel's unit and full_scale were set, for an error about them: the config
    file's line (or the command-line flag), and the database's ``SG_`` line when the unit is
    the database's own."""

    database_path: Path
    message: object
    signal: object
    config_file: Path | None
    config_prefix: tuple[str, ...]
    flags: dict[str, str] | None

    def error(self, exc: ConfigError, channel: str, spec: ChannelMap) -> InputError:
        key = exc.field.rsplit(".", 1)[-1] if exc.field else "unit"
        field = f"{'.'.join(self.config_prefix)}.{channel}.{key}"
        flag = f"{self.flags.get(key, key)} {channel}" if self.flags is not None else None
        problem = exc.message
        if key == "unit" and spec.unit is None:  # the database's own unit
            sg_line = _sg_line(self.database_path, self.message, self.signal)
            name = Path(self.database_path).name + (f":{sg_line}" if sg_line else "")
            if self.config_file is None:
                override = f"{flag}=UNIT" if flag else field
                return InputError(
                    self.database_path,
                    f"{problem} (set {override} to override the database's unit)",
                    line=sg_line,
                    field=f"SG_ {self.signal.name}",
                )
            problem += f" (the unit {name} gives {self.message.name}.{self.signal.name}; set `unit` to override it)"
        elif flag is not None:
            return InputError(None, problem, field=flag)
        elif self.config_file is None:
            return InputError(self.database_path, f"{problem} (from {field})")
        loc = (*self.config_prefix, channel, key if getattr(spec, key) is not None else "signal")
        line = None
        with contextlib.suppress(OSError, InputError):
            line = toml_line_of(read_text(self.config_file), loc)
        return InputError(self.config_file, problem, line=line, field=field)
