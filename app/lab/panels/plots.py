"""The "Plots" panel: the driver's turn beside what INASY would command, and seven reservoir
units (the paper's Fig. 6b) with a marker when a target appears; both mark a behaviour switch."""

from __future__ import annotations

import numpy as np
import viser.uplot as vu

from app.lab.host import Host, Panel
from app.lab.snapshot import Snapshot

UNIT_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2")
#: The mark of a behaviour switch (Drive with: Behaviour), in both plots.
SWITCH_SERIES = vu.Series(label="behaviour switched", stroke="#6a3d9a", fill="rgba(106,61,154,0.30)", width=1.0,
                          scale="marker")


class PlotsPanel(Panel):
    def __init__(self, host: Host):
        super().__init__(host)
        gui = host.gui
        P = 2
        with gui.add_folder("Plots"):
            self.turn = gui.add_uplot(
                data=(np.arange(P, dtype=float), np.zeros(P), np.zeros(P), np.zeros(P)),
                series=(vu.Series(label="step"), vu.Series(label="turn (driver)", stroke="#d62728", width=1.5),
                        vu.Series(label="INASY would", stroke="#1f77b4", width=1.0), SWITCH_SERIES),
                scales={"x": vu.Scale(time=False, auto=True), "y": vu.Scale(auto=False, range=(-16.0, 16.0)),
                        "marker": vu.Scale(auto=False, range=(0.0, 1.0))},
                title="Turn (degrees)", aspect=2.2)
            self.units = gui.add_uplot(
                data=(np.arange(P, dtype=float),) + tuple(np.zeros(P) for _ in range(9)),
                series=(vu.Series(label="step"),)
                + tuple(vu.Series(label=f"x{i + 1}", stroke=c, width=1.0) for i, c in enumerate(UNIT_COLOURS))
                + (vu.Series(label="target appears", stroke="#e0a800", fill="rgba(240,190,0,0.35)",
                             width=1.0, scale="marker"), SWITCH_SERIES),
                scales={"x": vu.Scale(time=False, auto=True), "y": vu.Scale(auto=False, range=(-1.0, 1.0)),
                        "marker": vu.Scale(auto=False, range=(0.0, 1.0))},
                title="Reservoir: 7 units", aspect=2.2)

    def draw(self, snap: Snapshot) -> None:
        """Update both plots (the dashboard calls this at the plots' own rate)."""
        t = snap.plot_t
        if len(t) < 2:
            return
        shadow = snap.plot_shadow
        if np.isnan(shadow).all():
            shadow = snap.plot_turn        # no comparison: the line lies under the driver's
        self.turn.data = (t, snap.plot_turn, np.nan_to_num(shadow), snap.plot_switch)
        self.units.data = (t,) + tuple(snap.plot_units) + (snap.plot_appear, snap.plot_switch)
