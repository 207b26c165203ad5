"""One message format for invalid settings: railldv.errors.format_validation_error."""

from __future__ import annotations

import pytest
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from railldv.config import load_config
from railldv.errors import ConfigError, InvalidParameterError, format_validation_error
from railldv.io.mapping import parse_mapping
from railldv.processing.options import resolve_options
from railldv.separation import separate
from railldv.validation.options import resolve_validation_options


class _Inner(BaseModel):
    model_config = ConfigDict(extra="forbid")
    rate_hz: float = Field(1.0, gt=0)
    name: str = "a"


class _Outer(BaseModel):
    model_config = ConfigDict(extra="forbid")
    inner: _Inner = _Inner()
    low: float = 0.0
    high: float = 1.0

    @model_validator(mode="after")
    def _ordered(self) -> _Outer:
        if not self.low < self.high:
            raise ValueError(f"low ({self.low}) must be below high ({self.high})")
        return self


def _error(**data) -> ValidationError:
    with pytest.raises(ValidationError) as info:
        _Outer.model_validate(data)
    return info.value


def test_field_path_problem_and_value_on_one_line():
    msg = format_validation_error(_error(inner={"rate_hz": -3}), "invalid thing from t.toml")
    assert msg == ("invalid thing from t.toml: inner.rate_hz: Input should be greater than 0 "
                   "(got -3)")
    assert "\n" not in msg


def test_unknown_key_says_how_to_fix_and_every_error_is_listed():
    exc = _error(inner={"rate": 1, "name": 5}, extra=1)
    msg = format_validation_error(exc, "bad", see="'railldv config show'")
    fix = "unknown key (check the spelling; see 'railldv config show')"
    assert f"inner.rate: {fix}" in msg and f"extra: {fix}" in msg
    assert "inner.name: Input should be a valid string (got 5)" in msg
    assert msg.count(": ") == 4  # the heading's and one per error
    assert "(got 1)" not in msg  # an unknown key's value says nothing
    assert format_validation_error(exc, "bad").count("unknown key (check the spelling)") == 2


def test_prefix_root_value_error_and_long_values():
    exc = _error(low=2.0, high=1.0)  # an error of the whole object, raised as ValueError
    assert format_validation_error(exc, "h") == "h: (top level): low (2.0) must be below high (1.0)"
    assert format_validation_error(exc, "h", root="(config)").startswith("h: (config): low")
    assert format_validation_error(exc, "h", prefix="process.").startswith("h: process: low")
    nested = format_validation_error(_error(inner={"rate_hz": 0}), "h", prefix="process.")
    assert nested.startswith("h: process.inner.rate_hz: ")
    long = format_validation_error(_error(inner={"name": list(range(100))}), "h")
    assert long.endswith("...)") and len(long) < 120
    whole = format_validation_error(_error(inner=[1, 2]), "h")  # wrong type of a whole table
    assert "(got [1, 2])" in whole
    table = format_validation_error(_error(inner={"rate_hz": "x"} | {"name": {"a": 1}}), "h")
    assert "inner.name: Input should be a valid string;" not in table  # no dict shown...
    assert "inner.name: Input should be a valid string" in table
    assert "{'a': 1}" not in table


@pytest.mark.parametrize(("call", "error", "expected"), [
    (lambda: load_config("vtrack", {"track.sleeper_spacing_m": -1.0}), ConfigError,
     "invalid configuration from overrides: track.sleeper_spacing_m: Input should be greater "
     "than 0 (got -1.0)"),
    (lambda: resolve_options({"block_sleepers": 0}), ConfigError,
     "invalid processing options: process.block_sleepers: "),
    (lambda: resolve_options({"colour": 1}), ConfigError,
     "invalid processing options: process.colour: unknown key (check the spelling)"),
    (lambda: resolve_validation_options({"bands_per_octave": 0}), ConfigError,
     "invalid validation options: validation.bands_per_octave: "),
    (lambda: separate([0.0] * 200, 1e5, {"spike_percent": 150}), InvalidParameterError,
     "invalid separation parameters: spike_percent: "),
    (lambda: parse_mapping({"ldv": {"sampling": 1}}, "m.toml"), ConfigError,
     "m.toml: invalid import mapping: "),
])
def test_every_settings_error_of_railldv_has_this_format(call, error, expected):
    with pytest.raises(error) as info:
        call()
    msg = str(info.value)
    assert msg.startswith(expected), msg
    assert "Value error, " not in msg and "\n" not in msg
