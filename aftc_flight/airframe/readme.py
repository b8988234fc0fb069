"""Write the table of every number of the aircraft into ``aircraft/wvu_yf22/README.md``.

The table between the markers is generated from the data file (a test checks it is current);
the text around it is hand-written. Run ``python -m aftc_flight.airframe.readme`` after editing
``yf22_data.json``.
"""

from __future__ import annotations

from .data import AirframeData, load_airframe_data
from .xmlgen import AIRCRAFT_DIR

BEGIN = "<!-- BEGIN GENERATED NUMBERS (python -m aftc_flight.airframe.generate) -->"
END = "<!-- END GENERATED NUMBERS -->"


def _cell(text: str) -> str:
    return str(text).replace("|", "/").replace("\n", " ")


def numbers_table(data: AirframeData) -> str:
    """Markdown table: section, name, value, tag, source (pure function)."""
    rows = ["| section | name | value | tag | source |", "|---|---|---|---|---|"]
    for section in ("reference_condition", "geometry", "mass", "propulsion", "actuators"):
        for name, e in data.raw[section].items():
            rows.append(f"| {section} | {name} | {e['value']:g} | {e['tag']} | {_cell(e['source'])} |")
    for name, e in data.raw["validity"].items():
        value = f"{e['min']:g} to {e['max']:g}" if "min" in e else f"below {e['max']:g}"
        rows.append(f"| validity | {name} | {value} | {e['tag']} | {_cell(e['source'])} |")
    for t in data.aero:
        rows.append(f"| aero {t.axis} ({t.group}, per {t.var}) | {t.name} | {t.value:g} | {t.tag} | {_cell(t.source)} |")
    for g in data.gear:
        rows.append(
            f"| gear | {g['name']} | x {g['x_m']:g} m, y {g['y_m']:g} m, z {g['z_m']:g} m, "
            f"k {g['spring_npm']:g} N/m, c {g['damping_npmps']:g} N s/m | {g['tag']} | {_cell(g['source'])} |"
        )
    return "\n".join(rows)


def update_readme(data: AirframeData | None = None) -> None:
    data = data if data is not None else load_airframe_data()
    path = AIRCRAFT_DIR / data.name / "README.md"
    text = path.read_text()
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{path}: markers {BEGIN!r} / {END!r} not found")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    path.write_text(head + BEGIN + "\n" + numbers_table(data) + "\n" + END + tail)


if __name__ == "__main__":  # pragma: no cover
    update_readme()
    print("updated aircraft README table")
