"""Settings of the sleeper-condition assessment (pydantic; ``railldv assess`` options)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field


class ConditionSettings(BaseModel):
    """How sleepers are compared and when one is flagged."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    neighbours: int = Field(
        6, ge=2, le=50, description="sleepers on each side forming a sleeper's neighbourhood [-]")
    skip_adjacent: int = Field(
        1, ge=0, le=5, description="nearest sleepers on each side left out of the neighbourhood "
        "(a void shares its load with them, so they differ too) [-]")
    false_flag_rate: float = Field(
        0.01, gt=0, lt=0.5, description="alpha: share of sound sleepers flagged by chance; a "
        "sleeper is flagged when its p-value is below it [-]")
    seen_z: float = Field(
        2.0, gt=0, description="a run 'sees' an anomaly when its own |z| of the deciding "
        "feature exceeds this, with the same sign [-]")
    position_tolerance_spacings: float = Field(
        0.5, gt=0, le=0.5, description="recordings' sleepers within this many spacings of one "
        "chainage are the same sleeper [-]")
    calibration_bins: int = Field(
        4, ge=1, le=20, description="bins of measurement uncertainty (SNR, runs) over which "
        "the scale of each feature is estimated [-]")
    min_per_bin: int = Field(25, ge=5, description="fewest sleepers in a calibration bin [-]")
    scored: tuple[str, ...] = Field(
        ("passage_db", "sleeper_db", "quasi_static_m_s"), description="features that make "
        "the score (the others are reported, with their z, but left out of it); when none "
        "of them is in the runs (results processed before passage_features existed) every "
        "feature is scored. The default, the raw LDV level over the sleeper's pitch and on "
        "the sleeper alone, and the quasi-static velocity on the sleeper, was chosen on "
        "development lines (seeds 1, 2 and 4, 20 km/h): the quasi-static velocity separates "
        "missing pads and voids (AUC 1.0 there, one run or two), the two levels keep the "
        "default of before for results without it, and each further feature adds more "
        "chance maxima on sound sleepers than it adds signal; () scores every feature")
    unscored: tuple[str, ...] = Field(
        (), description="features reported but left out of the score")
    null: Literal["student", "student-fit", "normal"] = Field(
        "student", description="distribution of a sound sleeper's z: student (Student t "
        "with null_dof degrees of freedom: heavier tails than the normal, as rail-"
        "irregularity hot spots make them), student-fit (the degrees of freedom fitted per "
        "feature to the line's own z: for long lines with few defects; the defects make the "
        "fit heavier) or normal")
    null_dof: float = Field(
        8.0, ge=2.5, le=1000, description="degrees of freedom of the student null; 8 was "
        "measured on a simulated sound line of the ballasted preset (maximum-likelihood fits "
        "per feature 6 to 36, the vibration level 7.9), not on the evaluation lines [-]")
    combine: Literal["mahalanobis", "max"] = Field(
        "max", description="how the features' z combine: mahalanobis (z' R^-1 z "
        "with R their robust correlation, chi-square p-value: defects move several features "
        "at once; its chi-square p-values proved too optimistic on the heavy tails of "
        "real features) or max (largest |z|, Sidak p-value; the default)")

    def scored_mask(self, names: tuple[str, ...]) -> list[bool]:
        """Which of ``names`` make the score (see ``scored`` and ``unscored``)."""
        chosen = set(self.scored) & set(names)
        return [(not chosen or n in chosen) and n not in self.unscored for n in names]


class CampaignSettings(BaseModel):
    """A campaign study: simulated lines with injected defects, at several speeds and runs."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    speeds_kmh: tuple[float, ...] = Field((10.0, 20.0, 30.0), min_length=1,
                                          description="speeds of the runs [km/h]")
    n_runs: int = Field(2, ge=1, le=10, description="runs over the line at each speed [-]")
    n_sleepers: int = Field(200, ge=30, le=20_000, description="sleepers of the line [-]")
    defects_per_kind: int = Field(5, ge=1, le=200, description="injected defects of each "
                                  "kind [-]")
    kinds: tuple[str, ...] = Field(
        ("void", "soft_pad", "missing_pad", "stiff_pad", "degraded_ballast"), min_length=1,
        description="defect kinds injected (railldv.config.DEFECT_KINDS)")
    void_gap_m: float = Field(0.5e-3, ge=0, le=0.05, description="gap under a voided "
                              "sleeper [m]")
    min_defect_spacing: int = Field(6, ge=3, description="fewest sleepers between two "
                                    "defects [-]")
    line_seed: int = Field(100, ge=0, description="the line: supports, irregularity, "
                           "defect positions [-]")
    run_seed: int = Field(1000, ge=0, description="first run's noise and clock seed [-]")
    speed_step: float = Field(0.03, ge=0, le=0.1, description="run r goes at (1 + r x this) "
                              "x the speed: repeated runs are never at exactly one speed [-]")

    def check_kinds(self) -> None:
        from railldv.config import DEFECT_KINDS
        from railldv.errors import InvalidParameterError

        bad = [k for k in self.kinds if k not in DEFECT_KINDS]
        if bad:
            raise InvalidParameterError(f"unknown defect kinds {bad}; choose from "
                                        f"{', '.join(DEFECT_KINDS)}")
        need = len(self.kinds) * self.defects_per_kind * self.min_defect_spacing + 16
        if need > self.n_sleepers:
            raise InvalidParameterError(
                f"{len(self.kinds) * self.defects_per_kind} defects spaced "
                f"{self.min_defect_spacing} apart need about {need} sleepers; the line has "
                f"{self.n_sleepers} (raise n_sleepers or lower defects_per_kind)")
