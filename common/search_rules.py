"""The ``[search]`` rules of a run: presets, a file's rules rewritten, a run's read back.

``RULES`` (``common.scenario``) names the presets; ``with_search`` is how ``--rules``,
``--order``, ``--expansion`` and ``--goal-only-at-limit`` reach a run: its scenario text
is rewritten, so the run row records the rules it ran with, and ``recorded_rules`` reads
them back for ``status`` and the reports.
"""

from __future__ import annotations

import functools
import re

from locoman.common.errors import ModeError, ScenarioError
from locoman.common.scenario import EXPANSIONS, ORDERS, RULES
from locoman.common.scenario_files import parse_scenario

#: the ``[search]`` rules a run may choose without editing its file, with their options
SEARCH_RULES = {
    "expansion": EXPANSIONS,
    "order": ORDERS,
    "goal_only_at_limit": ("true", "false"),  # a TOML boolean, written unquoted
}


def rule_text(value: str | bool) -> str:
    """A ``[search]`` rule's value as ``SEARCH_RULES`` spells it (booleans: true / false)."""
    return ("true" if value else "false") if isinstance(value, bool) else value


def with_search(text: str, source: str, **rules: str | bool | None) -> str:
    """The scenario text with ``[search]`` rules set (None keeps the file's; a boolean
    rule takes True/False or "true"/"false"). ``rules`` is the preset (``RULES``): set,
    it replaces the file's preset *and* drops the file's own ``SEARCH_RULES`` lines, so
    ``rules="paper"`` is the paper's setting exactly; the ``SEARCH_RULES`` keys given
    then override it. Each line is rewritten in the ``[search]`` table, or added under
    its header; the result must still parse. ``ScenarioError`` (one line, naming the
    valid options) on an unknown rule or value, or a file without ``[search]``."""
    table = re.search(r"^\[search\][^\n]*\n(.*?)(?=^\[|\Z)", text, re.MULTILINE | re.DOTALL)
    if table is None:
        raise ScenarioError(f"{source}: no [search] table to set {', '.join(rules)} in")
    body = table.group(1)
    valid = {"rules": tuple(RULES), **SEARCH_RULES}
    for key in rules:
        if key not in valid:
            raise ScenarioError(f"{source}: no [search] rule {key!r}; valid: {', '.join(valid)}")
    if rules.get("rules") is not None:
        for key in SEARCH_RULES:
            body = re.sub(rf"^\s*{key}\s*=[^\n]*\n", "", body, flags=re.MULTILINE)
    for key, value in sorted(rules.items(), key=lambda kv: kv[0] != "rules"):
        if value is None:
            continue
        value = rule_text(value)
        if value not in valid[key]:
            # the value comes from the caller (--order, ...), not from the file
            raise ScenarioError(
                f"--{key.replace('_', '-')}: {value!r}; valid: {', '.join(valid[key])}"
            )
        toml = value if value in ("true", "false") else f'"{value}"'
        line = re.compile(rf'^(\s*{key}\s*=\s*)(?:"[^"\n]*"|true|false)', re.MULTILINE)
        body, n = line.subn(lambda m, t=toml: m.group(1) + t, body, count=1)
        if n == 0:
            body = f"{key} = {toml}\n" + body
    text = text[: table.start(1)] + body + text[table.end(1) :]
    parse_scenario(text, source)
    return text


@functools.lru_cache(maxsize=64)
def recorded_rules(scenario_text: str) -> dict | None:
    """The ``[search]`` rules a run's recorded scenario text ran with: the preset name
    (``discovery``, ``paper`` or ``custom``), its three keys and widening's k and α;
    None if it does not parse."""
    try:
        s = parse_scenario(scenario_text, source="run").search
    except (ScenarioError, ModeError):
        return None
    if s is None:
        return None
    return {
        "rules": s.rules,
        "expansion": s.expansion,
        "order": s.order,
        "goal_only_at_limit": s.goal_only_at_limit,
        "widening_k": s.widening_k,
        "widening_alpha": s.widening_alpha,
    }


def rules_summary(rules: dict | None) -> str:
    """A run's ``recorded_rules`` in one line: ``discovery: expansion widening (k 1,
    α 0.5), order stance, goal modes only at the limit``."""
    if rules is None:
        return "unknown (the run's scenario text does not parse)"
    expansion = rules["expansion"]
    if expansion == "widening" and "widening_k" in rules:
        expansion += f" (k {rules['widening_k']:g}, α {rules['widening_alpha']:g})"
    limit = "goal modes only" if rules["goal_only_at_limit"] else "all of Γ"
    return f"{rules['rules']}: expansion {expansion}, order {rules['order']}, {limit} at the limit"
