"""``aftc-flight list`` reads well piped, names the keys a scenario accepts; shipped scenarios by name."""

from __future__ import annotations

import json
import os
import textwrap

from aftc_flight import cli
from aftc_flight.data import SCENARIOS_DIR, shipped_scenario, shipped_scenario_names
from aftc_flight.scenario import load_scenario


def test_list_piped_is_never_wrapped(capsys):
    assert cli.main(["list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    yf22 = tuple(cli.plants.PLANTS["yf22"].actuator_channels)
    # one line holds every actuator channel (rich wrapped it at 80 columns when piped)
    line = next(ln for ln in lines if ln.strip().startswith("actuator_channels: aileron_left"))
    assert all(c in line.split(": ", 1)[1].split(", ") for c in yf22)
    # every line is a section, or "key: value" (no continuation lines)
    for ln in lines:
        assert ln.startswith(" ") or ":" not in ln or ln.split(":")[0].isidentifier()
        assert not ln.startswith(tuple(f"{c}," for c in yf22))


def test_list_names_keys_the_scenario_accepts(tmp_path, capsys):
    assert cli.main(["list", "channels", "--json"]) == 0
    units = json.loads(capsys.readouterr().out)["yf22"]["channel_units"]
    assert units["aileron"].startswith("amplitude_deg") and units["p"].startswith("amplitude_dps")
    for channel, mode in (("aileron", "bias"), ("p", "bias"), ("vt", "bias")):
        for key in units[channel].split(" or "):
            path = tmp_path / f"{channel}_{key}.yaml"
            path.write_text(textwrap.dedent(f"""\
                extends: {SCENARIOS_DIR / 'base' / 'yf22_paper.yaml'}
                name: keys
                duration_s: 5
                faults:
                  - channel: {channel}
                    mode: {mode}
                    shape: {{type: step, start_s: 1, {key}: 0.5}}
            """), encoding="utf-8")
            assert load_scenario(path).faults[0].channel == channel


def test_shipped_scenarios_by_name(tmp_path, capsys, monkeypatch):
    names = shipped_scenario_names()
    assert "paper/aileron_triangle" in names and not any(n.startswith("base/") for n in names)
    assert shipped_scenario("paper/aileron_triangle") == SCENARIOS_DIR / "paper" / "aileron_triangle.yaml"
    assert shipped_scenario("scenarios/paper/aileron_triangle.yaml") is not None
    assert shipped_scenario("../paper/aileron_triangle") is None and shipped_scenario("nope") is None
    monkeypatch.chdir(tmp_path)  # no scenarios/ here: the name alone finds the shipped file
    assert not os.path.exists("paper/aileron_triangle.yaml")
    assert cli.main(["validate", "paper/aileron_triangle", "lfc/attack_step"]) == 0
    out = capsys.readouterr().out
    assert out.count("ok  ") == 2 and str(SCENARIOS_DIR) in out
    assert cli.main(["validate", "paper/no_such_case"]) == cli.EXIT_BAD_INPUT


def test_warnings_are_printed_by_validate_and_run_without_failing(tmp_path, capsys):
    path = tmp_path / "warn.yaml"
    path.write_text(textwrap.dedent(f"""\
        extends: {SCENARIOS_DIR / 'base' / 'yf22_paper.yaml'}
        name: warn
        duration_s: 0.5
        commands:
          alpha_deg: [{{type: constant, value: 14}}]
    """), encoding="utf-8")
    assert cli.main(["validate", str(path)]) == 0
    err = capsys.readouterr().err
    assert f"{path}:5:3: commands.alpha_deg: warning: " in err and err.count("\n") == 1
    assert cli.main(["run", str(path), "--controller", "ndi", "--engine", "python", "--quiet", "--no-plots",
                     "--out", str(tmp_path / "o")]) == 0
    assert "warning: " in capsys.readouterr().err  # even with --quiet
