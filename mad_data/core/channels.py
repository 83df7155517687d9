"""The canonical channels, apart from the options that map them: the decoding path of a single
log needs their names without importing pydantic (the ``[can]`` options models, ~0.1 s)."""

#: The canonical channels every driver's telemetry has, in this column order.
CHANNELS = ("speed_mps", "throttle_pct", "brake_pct", "steering_deg")


class MessageSignal:
    """The two halves of a channel's ``signal`` (``MESSAGE.SIGNAL``), for the options model and
    the single-log path's plain record alike."""

    signal: str

    @property
    def message(self) -> str:
        return self.signal.split(".", 1)[0]

    @property
    def signal_name(self) -> str:
        return self.signal.split(".", 1)[1]
