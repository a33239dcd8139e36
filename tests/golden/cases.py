"""The fixed commands whose outputs the golden test keeps byte-identical.

Each case is a list of steps; a step is an argument list for ``localize``.
``{tmp}`` in an argument is the case's scratch folder, ``{maps}`` and
``{datasets}`` the shipped example folders. Every file a case writes under
``{tmp}`` and every step's stdout and exit code are compared.
"""

from __future__ import annotations

CORR = "{maps}/two-corridors.yaml"
CORR_EQ = "{maps}/two-corridors-equal.yaml"
OFFICE = "{maps}/office.yaml"
HALL = "{maps}/hall.yaml"
LANDMARKS = "{maps}/landmarks.yaml"

CASES: dict[str, list[list[str]]] = {
    "corridors-equal": [
        ["sivia", CORR_EQ, "{datasets}/two-corridors-equal.csv", "--no-timings", "--format", "text"],
        [
            "sivia", CORR_EQ, "{datasets}/two-corridors-equal.csv", "--no-timings",
            "--boxes", "{tmp}/boxes.csv", "--plot", "{tmp}/plot.svg", "--truth", "1,1.2,20deg",
        ],
    ],
    "corridors-json-boxes": [
        ["sivia", CORR, "{datasets}/two-corridors.csv", "--no-timings", "--boxes", "{tmp}/boxes.json"],
    ],
    "office": [
        ["sivia", OFFICE, "{datasets}/office.csv", "--no-timings", "--outliers", "2",
         "--boxes", "{tmp}/b.csv"],
        ["sivia", OFFICE, "{datasets}/office.csv", "--no-timings", "--outliers", "1"],
    ],
    "simulate-sivia-cone": [
        ["simulate", CORR, "--pose", "1,1.2,20deg", "--model", "cone", "--seed", "4", "-o", "{tmp}/scan.csv"],
        [
            "sivia", CORR, "{tmp}/scan.csv", "--model", "cone", "--range-max", "10", "--no-timings",
            "--boxes", "{tmp}/boxes.csv",
        ],
    ],
    "simulate-hall-outliers": [
        ["simulate", HALL, "--pose", "1.8,2.1,30deg", "--outliers", "3", "--seed", "3",
         "-o", "{tmp}/scan.csv"],
        ["sivia", HALL, "{tmp}/scan.csv", "--outliers", "3", "--no-timings", "--eps", "0.05",
         "--eps-theta", "3deg"],
    ],
    "simulate-office-ring": [
        ["simulate", OFFICE, "--pose", "2,1.5,-40deg", "--sensors", "16", "--ring-radius", "0.2",
         "--outliers", "2", "--outlier-kind", "short", "--seed", "7"],
    ],
    "inconsistent": [
        ["simulate", CORR, "--pose", "1,1.2,20deg", "--outliers", "5", "--seed", "2", "-o", "{tmp}/scan.csv"],
        ["sivia", CORR, "{tmp}/scan.csv", "--no-timings"],
    ],
    "bearings": [
        ["bearings", LANDMARKS, "{datasets}/landmarks_bearings.csv"],
        ["bearings", LANDMARKS, "{datasets}/landmarks_bearings.csv", "--method", "ml", "--format", "text",
         "--plot", "{tmp}/bearings.svg", "--truth", "4,3,30deg"],
        ["bearings", LANDMARKS, "{datasets}/landmarks_batch.csv", "--method", "linear"],
        ["bearings", LANDMARKS, "{datasets}/landmarks_batch.csv", "--outliers", "auto"],
    ],
    "simulate-bearings": [
        ["simulate", LANDMARKS, "--pose", "4,3,30deg", "--bearings", "--seed", "5", "-o", "{tmp}/b.csv"],
        ["bearings", LANDMARKS, "{tmp}/b.csv", "--outliers", "1"],
    ],
    "map-show": [
        ["map", "show", OFFICE],
        ["map", "show", HALL, "--plot", "{tmp}/hall.svg"],
    ],
    "map-import-ros": [
        ["map", "import", "{tmp}/room.yaml", "-o", "{tmp}/room-map.yaml", "--report", "{tmp}/report.json"],
        ["map", "show", "{tmp}/room-map.yaml"],
    ],
    "bad-input": [
        ["sivia", CORR, "{tmp}/missing.csv"],
        ["sivia", CORR, "{datasets}/two-corridors.csv", "--eps", "abc"],
    ],
}
