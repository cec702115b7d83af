"""The one palette of ssa-sim's figures, report and Foxglove scenes.

Colours are the Okabe & Ito (2008) palette, safe for the common colour-vision
deficiencies; maps use ``viridis``. Colour is never the only cue: series that can
overlap (one per sensor, one per error kind) also differ in line style and marker, so a
line hidden under another still shows its markers. Objects are drawn as in the seed's
Figure 5.11: class F black, class G vermillion (on the entropy map, whose viridis dark
end would hide black, the true objects are open orange / sky blue diamonds and the
decisions filled black / vermillion ones). Importing this module imports nothing
else (the Foxglove exporter uses it without matplotlib).
"""

from __future__ import annotations

__all__ = [
    "OKABE_ITO", "OKABE_ITO_RGB", "rgb", "SENSOR_COLOURS", "SENSOR_RGB", "CLASS_COLOURS", "SCENE_CLASS_RGB",
    "STATE_COLOURS", "EARTH_COLOUR", "ERROR_COLOURS", "ENTROPY_COLOUR", "STATUS_COLOURS", "LINE_STYLES", "MARKERS",
    "sensor_colour", "series_style",
]

#: Okabe & Ito (2008) colour-blind-safe palette, as hex
OKABE_ITO = {
    "black": "#000000", "orange": "#E69F00", "sky": "#56B4E9", "green": "#009E73",
    "yellow": "#F0E442", "blue": "#0072B2", "vermillion": "#D55E00", "purple": "#CC79A7",
}


def rgb(colour: str) -> tuple[float, float, float]:
    """A ``#RRGGBB`` colour as (r, g, b) floats in [0, 1]."""
    h = colour.lstrip("#")
    if len(h) != 6:
        raise ValueError(f"colour: {colour!r}; expected #RRGGBB")
    return tuple(int(h[i:i + 2], 16) / 255.0 for i in (0, 2, 4))


#: the same palette as (r, g, b) floats (Foxglove colours)
OKABE_ITO_RGB = {name: rgb(hex_) for name, hex_ in OKABE_ITO.items()}
#: per-sensor colours, in sensor order (cycled); green, black and vermillion are kept for the Earth and objects
SENSOR_COLOURS = [OKABE_ITO[k] for k in ("blue", "orange", "purple", "sky", "yellow")]
SENSOR_RGB = [rgb(c) for c in SENSOR_COLOURS]
#: object class colours: 1 = F black, 2 = G vermillion (the seed's Figure 5.11: F black, G red)
CLASS_COLOURS = {1: OKABE_ITO["black"], 2: OKABE_ITO["vermillion"]}
#: the same in a 3-D scene, where pure black would have no shading: F a near-black grey
SCENE_CLASS_RGB = {1: (0.15, 0.15, 0.15), 2: OKABE_ITO_RGB["vermillion"]}
#: line colours per cell state for K = 3 (empty, F, G); K = 2 uses the first two (empty, object)
STATE_COLOURS = [OKABE_ITO["blue"], OKABE_ITO["black"], OKABE_ITO["vermillion"]]
EARTH_COLOUR = OKABE_ITO["green"]
#: the entropy line of the cell figure
ENTROPY_COLOUR = OKABE_ITO["orange"]
#: the kinds of wrong decision (Figure 5.4)
ERROR_COLOURS = {"missed": OKABE_ITO["vermillion"], "false": OKABE_ITO["blue"], "misclassified": OKABE_ITO["purple"]}
#: the run status in the HTML report (also in bold, so colour is not the only cue); other statuses stay uncoloured
STATUS_COLOURS = {"completed": OKABE_ITO["green"], "interrupted": OKABE_ITO["vermillion"],
                  "failed": OKABE_ITO["vermillion"]}
#: line styles and markers of overlapping series, cycled with the colours
LINE_STYLES = ["-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1))]
MARKERS = ["o", "s", "^", "v", "D", "P", "X"]


def sensor_colour(i: int) -> str:
    """The colour of the i-th sensor (cycled)."""
    return SENSOR_COLOURS[i % len(SENSOR_COLOURS)]


def series_style(i: int, n_series: int, n_points: int, *, n_marks: int = 8) -> dict:
    """Matplotlib line keywords for series i of n_series drawn on n_points points.

    Colour, line style and marker all change with i, and the ``n_marks`` markers of each
    series sit at positions shifted by i / n_series of their spacing, so that series lying
    on top of one another still show every marker.
    """
    every = max(1, n_points // n_marks)
    start = min(n_points - 1, (i * every) // max(1, n_series)) if n_points else 0
    return dict(color=sensor_colour(i), ls=LINE_STYLES[i % len(LINE_STYLES)], marker=MARKERS[i % len(MARKERS)],
                markevery=(start, every), ms=5, mfc="white", mew=1.1)
