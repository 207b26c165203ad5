"""The base of every configuration section: frozen, strict, validated."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

GRAVITY_M_S2 = 9.81


class _Section(BaseModel):
    # allow_inf_nan=False: a bound such as gt=0 lets +inf through, and no physical parameter
    # of the model is infinite (f_H = inf was refused only later, by the band check)
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True,
                              allow_inf_nan=False)

