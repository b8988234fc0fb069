"""The YF-22 runner's pre-flight hook: a link fault that would fly silently wrong (a delay shorter than
half a step rounds to no delay) is refused with file:line and exit 2 before flying; sensor faults and
flyable link faults pass (the runner flies them through its sensor model and its links)."""

from __future__ import annotations

import textwrap

from aftc_flight import cli

SCENARIO = textwrap.dedent("""\
    name: refusal
    plant: yf22
    duration_s: 5.0
    faults:
      - channel: p
        mode: bias
        shape: {type: step, start_s: 1, amplitude_dps: 2}
      - channel: rudder
        mode: delay
        shape: {type: step, start_s: 1, amplitude_s: 0.001}
    controllers: [ndi]
""")


def test_unflyable_link_fault_is_refused_before_flying(tmp_path, capsys):
    p = tmp_path / "refusal.yaml"
    p.write_text(SCENARIO, encoding="utf-8")
    for argv in (["validate", str(p)], ["run", str(p), "--out", str(tmp_path / "out"), "--quiet"]):
        assert cli.main(argv) == cli.EXIT_BAD_INPUT
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "Traceback" not in err[0]
        assert err[0].startswith(f"{p}:10:5: ") and "faults[1].shape: delay on rudder: delay: 0.001 s" in err[0]
        assert "shorter than half a step" in err[0]
    assert not (tmp_path / "out" / "results.json").exists()


def test_sensor_fault_alone_validates(tmp_path, capsys):
    p = tmp_path / "sensor.yaml"
    p.write_text(SCENARIO.split("  - channel: rudder")[0] + "controllers: [ndi]\n", encoding="utf-8")
    assert cli.main(["validate", str(p)]) == 0, capsys.readouterr().err


def test_flyable_link_fault_validates(tmp_path, capsys):
    p = tmp_path / "link.yaml"
    p.write_text(SCENARIO.replace("amplitude_s: 0.001", "amplitude_s: 0.2"), encoding="utf-8")
    assert cli.main(["validate", str(p)]) == 0, capsys.readouterr().err
