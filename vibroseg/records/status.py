"""Every status vibroseg writes, as :class:`enum.StrEnum` defined once: a member
compares and serialises equal to its string, so meta.json, forces.json, summary.csv
and alpha_fit.json read and write the same bytes as the plain strings did."""

from __future__ import annotations

import enum


class RunStatus(enum.StrEnum):
    """The ``status`` of a run in its meta.json (docs/run-directory.md), and of its row
    in summary.csv and ``vibroseg status``."""

    #: written first: a run directory that still says so was cut off or is running
    RUNNING = "running"
    #: written last: the commit marker of a run (its files are all there)
    COMPLETE = "complete"
    #: the engine's stability checks stopped the run (the directory is kept)
    UNSTABLE = "unstable"
    #: the engine or the worker failed
    FAILED = "failed"
    #: SIGINT or SIGTERM
    INTERRUPTED = "interrupted"
    #: summary.csv only: an indexed run without a readable meta.json (never in meta.json)
    MISSING = "missing"
    #: ``vibroseg status`` only: a planned run not started yet (never in meta.json)
    QUEUED = "queued"


class RiseStatus(enum.StrEnum):
    """The rise rule's verdict (:func:`vibroseg.analysis.rise.rise_speed`): meta.json's
    ``rise.status``, forces.json's ``rise_status``, summary.csv's ``rise_status``."""

    #: climbed at least one small diameter, speed above 2 standard errors
    ROSE = "rose"
    #: climbed, but the speed is within 2 standard errors of 0 (or negative)
    RISE_NOT_SIGNIFICANT = "rise_not_significant"
    #: never climbed one small diameter above its start height
    DID_NOT_RISE = "did_not_rise"
    #: too few whole cycles for the start, the end or the rise window
    WINDOW_TOO_SHORT = "window_too_short"
    #: the bed has no intruder
    NO_INTRUDER = "no_intruder"

    @property
    def climbed(self) -> bool:
        """The rule found a climb with a rise window, significant or not (the drag and
        the net force are defined; whether intruders rise at a k is for its seeds)."""
        return self in (RiseStatus.ROSE, RiseStatus.RISE_NOT_SIGNIFICANT)


class AlphaStatus(enum.StrEnum):
    """Why alpha is or is not defined: forces.json's ``status``, summary.csv's
    ``alpha_status`` (:func:`vibroseg.analysis.forces.buoyancy_and_alpha`)."""

    OK = "ok"
    NO_INTRUDER = "no_intruder"
    NO_STEADY_WINDOW = "no_steady_window"
    DID_NOT_RISE = "did_not_rise"
    RISE_NOT_SIGNIFICANT = "rise_not_significant"
    RISE_WINDOW_TOO_SHORT = "rise_window_too_short"
    GRADIENT_NOT_SIGNIFICANT = "gradient_not_significant"
    NET_FORCE_NOT_POSITIVE = "net_force_not_positive"
    #: summary.csv only: a complete run without a valid forces.json
    NOT_ANALYSED = "not_analysed"


class RunState(enum.StrEnum):
    """What a sweep does with a planned run (:func:`vibroseg.campaign.directory.run_state`,
    :func:`vibroseg.campaign.resume.plan_states`)."""

    #: complete and analysed: nothing
    DONE = "done"
    #: complete, forces.json missing or invalid: analyse it
    ANALYZE = "analyze"
    #: kept as the engine stopped it: nothing
    UNSTABLE = "unstable"
    #: cut off after a checkpoint: continue it
    RESUME = "resume"
    #: missing or cut off without a checkpoint: run it
    RUN = "run"
    #: a shorter complete run of the same lineage: extend it
    EXTEND = "extend"

    @property
    def simulates(self) -> bool:
        """The state runs the engine (run, resume, extend)."""
        return self in (RunState.RUN, RunState.RESUME, RunState.EXTEND)

    @property
    def todo(self) -> bool:
        """The state needs a worker (it simulates, or analyses)."""
        return self.simulates or self is RunState.ANALYZE


class FitStatus(enum.StrEnum):
    """The ``status`` of alpha_fit.json (ok, insufficient), of its ``rise_threshold``
    (undefined) and of a verification (ok, no_fit)."""

    OK = "ok"
    #: too few k values with an alpha to fit alpha(k)
    INSUFFICIENT = "insufficient"
    #: the rise threshold could not be estimated
    UNDEFINED = "undefined"
    #: verify: the campaign has no alpha fit
    NO_FIT = "no_fit"
