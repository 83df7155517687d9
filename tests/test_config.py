"""mad-data.toml: validated early, every problem with its line and field."""

import pytest

from mad_data.core.errors import ConfigError, InputError
from mad_data.core.units import converter
from mad_data.study_plan.config import load_config


def write(tmp_path, text):
    (tmp_path / "mad-data.toml").write_text(text)
    return tmp_path


BASE = """[can]
database = "can/vehicle.dbc"
[can.channels.speed_mps]
signal = "VEHICLE_SPEED.SPEED"
[can.channels.throttle_pct]
signal = "PEDALS.THROTTLE"
"""


def test_sample_config_loads_with_its_options(raw_copy):
    config = load_config(raw_copy)
    assert config.can.channels["speed_mps"].message == "VEHICLE_SPEED"
    assert config.can.channels["speed_mps"].signal_name == "SPEED"
    assert config.resample.rate_hz == 10.0 and config.resample.max_gap_s == 1.0
    assert config.driver_stats.stationary == "include"


def test_defaults_fill_what_the_file_leaves_out(tmp_path):
    config = load_config(write(tmp_path, BASE))
    assert config.study.drivers == "drivers.csv" and config.can.on_bad_frame == "error"


def test_unknown_key_is_named_with_its_line(tmp_path):
    with pytest.raises(ConfigError) as caught:
        load_config(write(tmp_path, BASE + "[resample]\nrate_hz = 10\nmax_gap = 2\n"))
    error = caught.value
    assert (error.line, error.field) == (9, "resample.max_gap")
    assert error.message == "Extra inputs are not permitted"


def test_unknown_channel_and_missing_speed(tmp_path):
    with pytest.raises(ConfigError, match=r"unknown channel\(s\) \['rpm'\]"):
        load_config(write(tmp_path, BASE + '[can.channels.rpm]\nsignal = "ENGINE.RPM"\n'))
    with pytest.raises(ConfigError, match=r"channel\(s\) \['speed_mps'\] must be mapped"):
        load_config(write(tmp_path, BASE.replace("speed_mps", "brake_pct")))


def test_bad_signal_name_and_bad_toml(tmp_path):
    with pytest.raises(ConfigError) as caught:
        load_config(write(tmp_path, BASE.replace('"PEDALS.THROTTLE"', '"THROTTLE"')))
    assert caught.value.field == "can.channels.throttle_pct.signal" and caught.value.line == 6
    with pytest.raises(ConfigError) as caught:
        load_config(write(tmp_path, BASE + "[resample\n"))
    assert caught.value.line == 7 and "not valid TOML" in caught.value.message


def test_paths_may_not_leave_the_raw_folder(tmp_path):
    with pytest.raises(ConfigError, match="leaves the raw folder") as caught:
        load_config(write(tmp_path, BASE.replace('"can/vehicle.dbc"', '"../../etc/vehicle.dbc"')))
    assert caught.value.field == "can.database"
    with pytest.raises(ConfigError, match="is absolute"):
        load_config(write(tmp_path, BASE.replace('"can/vehicle.dbc"', '"/etc/vehicle.dbc"')))


@pytest.mark.parametrize(
    "channel,unit,raw,expected",
    [
        ("speed_mps", "km/h", 36.0, 10.0),
        ("speed_mps", "kph", 72.0, 20.0),
        ("speed_mps", "mph", 10.0, 4.4704),
        ("speed_mps", "m/s", 3.5, 3.5),
        ("throttle_pct", "%", 12.5, 12.5),
        ("throttle_pct", "fraction", 0.25, 25.0),
        ("brake_pct", "switch", 1.0, 100.0),
        ("steering_deg", "rad", 3.141592653589793, 180.0),
    ],
)
def test_unit_conversion(channel, unit, raw, expected):
    assert converter(channel, unit, None, "f")([raw])[0] == pytest.approx(expected, rel=1e-12)


def test_pressure_needs_full_scale_and_unknown_units_are_refused():
    assert converter("brake_pct", "bar", 150.0, "f")([75.0])[0] == 50.0
    with pytest.raises(InputError, match="set full_scale"):
        converter("brake_pct", "bar", None, "can.channels.brake_pct.unit")
    with pytest.raises(InputError, match="cannot convert unit 'furlong/fortnight' into speed_mps"):
        converter("speed_mps", "furlong/fortnight", None, "can.channels.speed_mps.unit")
