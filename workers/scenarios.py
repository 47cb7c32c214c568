"""The worker's parsed scenarios, by digest: one parse per scenario per process.

A ``Job`` names its scenario by ``scenario_digest``; the first job of a digest a worker
gets also carries the TOML text (checked against the digest, then parsed and kept).
A later job without text is served from the cache; a digest the process never saw
raises ``MissingScenario`` (the coordinator then resends the text with the retry).
"""

from __future__ import annotations

from locoman.common.errors import MissingScenario, ScenarioError
from locoman.common.messages import Job
from locoman.common.scenario import Scenario
from locoman.common.scenario_files import parse_scenario, scenario_digest

_BY_DIGEST: dict[str, Scenario] = {}
parses = 0  # how many texts this process has parsed (a test reads it)


def scenario_for(job: Job) -> Scenario:
    """The parsed scenario of ``job`` (parsed once per digest per process)."""
    global parses
    cached = _BY_DIGEST.get(job.scenario_digest)
    if cached is not None:
        return cached
    if job.scenario_text is None:
        raise MissingScenario(f"scenario {job.scenario_digest[:12]} not held by this worker")
    if scenario_digest(job.scenario_text) != job.scenario_digest:
        raise ScenarioError(f"scenario text does not match its digest {job.scenario_digest[:12]}")
    parses += 1
    scenario = parse_scenario(job.scenario_text, source=job.scenario_name or "<job scenario>")
    _BY_DIGEST[job.scenario_digest] = scenario
    return scenario


def w_jerk(scenario: Scenario) -> float:
    """The jerk weight of eq. (15) (0 for a scenario without trajectory settings)."""
    return scenario.trajopt.w_jerk if scenario.trajopt else 0.0


def forget() -> None:
    """Drop every cached scenario (tests)."""
    _BY_DIGEST.clear()
