"""A scenario from the command line, as Drake's ``hardware_sim`` takes one: a file
(``--scenario FILE.yaml``), a YAML override (``--scenario-text '{...}'``), then one flag
per `Scenario` field, each over the one before.

The flags are made from the fields (`hcvae_common.typed.add_flags`): a field added to
`Scenario` is a flag of every command that runs a scenario, with its own help. Only the
nested configs (the gains, the faults) are set by a file or `--scenario-text`, and the
faults also by ``--fault NAME:VALUE``.
"""

from __future__ import annotations

import argparse
from dataclasses import fields, replace
from pathlib import Path

from drake_systems.scenario import FAULTS, ControllerGains, Faults, Scenario
from hcvae_common.typed import (
    add_flags,
    flag_names,
    from_data,
    given_flags,
    load_yaml_file,
    load_yaml_text,
)


def add_scenario_arguments(parser: argparse.ArgumentParser) -> None:
    """Adds ``--scenario``, ``--scenario-text``, a flag per `Scenario` field and
    ``--fault`` to `parser`."""
    group = parser.add_argument_group(
        "scenario", "a scenario file, a YAML override, then the flags, each over the one before"
    )
    group.add_argument(
        "--scenario",
        type=Path,
        default=None,
        metavar="FILE.yaml",
        help="a scenario file (a run's scenario.yaml runs it again)",
    )
    group.add_argument(
        "--scenario-text",
        default=None,
        metavar="YAML",
        help="scenario fields in YAML, e.g. '{force_gain: table2, gains: {kd: [35, 35, 150, 60, 60, 60]}}'",
    )
    add_flags(group, Scenario)
    group.add_argument(
        "--fault",
        action="append",
        default=None,
        metavar="NAME:VALUE",
        help="a fault of the real cell, repeatable: "
        + ", ".join(f"{name}:{unit.replace(' ', '_')}" for name, (_, unit) in FAULTS.items())
        + " (or none)",
    )


def scenario_from_args(args: argparse.Namespace, base: Scenario | None = None) -> Scenario:
    """The scenario the arguments describe: `base` (None: the defaults), then the file,
    the text and the flags given.

    Raises:
        ConfigError (a ValueError): a file, text or flag that does not fit the scenario,
            naming it and the field.
    """
    scenario = base if base is not None else Scenario()
    if args.scenario is not None:
        scenario = load_yaml_file(Scenario, args.scenario, defaults=scenario)
    if args.scenario_text is not None:
        scenario = load_yaml_text(Scenario, args.scenario_text, defaults=scenario)
    given = given_flags(Scenario, args)
    if given:
        scenario = from_data(Scenario, given, defaults=scenario, names=flag_names(Scenario))
    if args.fault is not None:
        scenario = replace(scenario, faults=Faults.parse(args.fault))
    return scenario


def scenario_fields_reference() -> str:
    """docs/SCENARIO.md: the scenario's fields, their flags, defaults and meanings, made
    from `Scenario` itself (tests/test_cli.py checks the file is current)."""
    from hcvae_common.typed import flag_of, to_data

    defaults = Scenario()
    rows = ["| field | flag | default | meaning |", "|---|---|---|---|"]
    for f in fields(Scenario):
        value = to_data(getattr(defaults, f.name))
        shown = "see below" if isinstance(value, dict) else f"`{value}`"
        flag = f"`{flag_of(f)}`" if f.metadata.get("flag", "") is not None else "file only"
        if isinstance(getattr(defaults, f.name), bool) and f.metadata.get("flag", "") is not None:
            flag = f"`--no-{f.name.replace('_', '-')}`" if value else f"`{flag_of(f)}`"
        rows.append(f"| `{f.name}` | {flag} | {shown} | {f.metadata.get('help', '')} |")
    nested = []
    for name, cls in (("gains", ControllerGains), ("faults", Faults)):
        value = to_data(getattr(defaults, name))
        items = ", ".join(f"`{k}: {v}`" for k, v in value.items())
        nested.append(f"- `{name}` (`{cls.__name__}`, its docstring says what each is): {items}")
    return "\n".join([_HEADER, *rows, "", _NESTED, *nested, ""])


_HEADER = """# Scenario reference

One run of the station, as `hcvae-run --scenario FILE.yaml` reads it and every run writes
it (`scenario.yaml`). Each field is also a flag of `hcvae-run` and `hcvae-show-diagram`
and an axis of `hcvae-sweep`. This page is made from `drake_systems.scenario.Scenario`
(`python -m hcvae_app.scenario_cli > docs/SCENARIO.md`).

```yaml
char: W
touch: grinding-short
height_offset_mm: 1.0
arm: iiwa
surface: tilted:10
force_gain: table2
gains: {kf: [0, 0, 0.3, 0, 0, 0]}
faults: {sensor_noise_n: 0.05}
```
"""
_NESTED = """The nested configs are set in a file or with `--scenario-text` (the faults also with
`--fault NAME:VALUE`), their defaults:
"""


if __name__ == "__main__":
    print(scenario_fields_reference(), end="")
