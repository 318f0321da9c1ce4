"""The "RECNA" panel: fit a readout (a Table 2 preset or a custom reservoir) on one recording
or two, and the list of fitted readouts."""

from __future__ import annotations

import viser

from app.lab.core import PRESETS, FitSpec
from app.lab.host import Host, Panel, last_job, set_content, set_options, show_job
from app.lab.panels.record import NO_RECORDING
from app.lab.snapshot import Snapshot

NO_EXTRA = "(none)"
#: The "Fit to" choices and the FitSpec labels they stand for.
FIT_TO = {"commanded turns": "commanded", "noise-averaged turns": "mean"}


class FitPanel(Panel):
    def __init__(self, host: Host):
        super().__init__(host)
        gui, guard = host.gui, host.guard
        fit = FitSpec()
        with gui.add_folder("RECNA", expand_by_default=False):
            self.preset = gui.add_dropdown("Model", list(PRESETS) + ["custom"], initial_value="RECNA1")
            self.size = gui.add_number("Size", initial_value=fit.size, min=2, max=5000, step=1)
            self.pools = gui.add_text("Pools (fraction:leak,...)", initial_value="1:1")
            self.radius = gui.add_number("Spectral radius", initial_value=fit.spectral_radius, min=0.01, max=5.0,
                                         step=0.01)
            self.scaling = gui.add_number("Input scaling", initial_value=fit.input_scaling, min=0.0, max=100.0,
                                          step=0.1, hint="x the paper's +-0.2 input weights (as recna reproduce)")
            self.ridge = gui.add_number("Ridge", initial_value=fit.ridge, min=0.0, max=1e3, step=1e-7)
            self.seed = gui.add_number("Seed", initial_value=fit.seed, min=0, max=2**31 - 1, step=1)
            self.extend = gui.add_number("Hard turns fitted as", initial_value=fit.extend_saturated, min=0.0,
                                         max=180.0, step=1.0,
                                         hint="0: as recorded; > 15: the teacher's turns of at least 'Hard turns "
                                              "from' degrees are fitted as +-this (recna fit --extend-saturated)")
            self.extend_from = gui.add_number("Hard turns from", initial_value=fit.extend_from, min=0.1, max=15.0,
                                              step=0.1, hint="the smallest turn fitted as 'Hard turns fitted as' "
                                                             "(recna fit --extend-from; 14.9: only the full turns)")
            self.fit_to = gui.add_dropdown("Fit to", list(FIT_TO),
                                           initial_value=next(k for k, v in FIT_TO.items() if v == fit.labels),
                                           hint="the teacher's commands, or their noise-averaged means "
                                                "(a recording with noise-averaged labels)")
            self.train_on = gui.add_dropdown("Train on", [NO_RECORDING])
            self.also_train_on = gui.add_dropdown("Also train on", [NO_EXTRA])
            self.add = gui.add_button("Add to the fit", icon=viser.Icon.PLUS,
                                      hint="train on several recordings: recordings of different behaviours "
                                           "make one readout of them all, the behaviour chosen while it drives")
            self.add.on_click(guard(self._add))
            self.clear = gui.add_button("Clear the added", icon=viser.Icon.X)
            self.clear.on_click(guard(self._clear))
            self.added_view = gui.add_markdown("")
            self.added: list[str] = []
            self.fit = gui.add_button("Fit", icon=viser.Icon.BRAIN)
            self.fit.on_click(guard(self._fit))
            self.progress = gui.add_progress_bar(0.0, animated=False)
            self.state = gui.add_markdown("")
            self.table = gui.add_markdown("")

    def spec(self) -> FitSpec:
        from reservoir import parse_pools

        preset = self.preset.value
        return FitSpec(preset=preset, size=int(self.size.value), spectral_radius=float(self.radius.value),
                       input_scaling=float(self.scaling.value), ridge=float(self.ridge.value),
                       seed=int(self.seed.value), extend_saturated=float(self.extend.value),
                       extend_from=float(self.extend_from.value), labels=FIT_TO[self.fit_to.value],
                       pools=parse_pools(self.pools.value) if preset == "custom" else ((1.0, 1.0),))

    def _fit(self, event) -> None:
        recording = self.train_on.value
        if recording == NO_RECORDING:
            raise ValueError("no recording to train on: press Record first")
        recordings = self.recordings()
        self.lab.fit(recordings, self.spec())
        set_content(self.state, f"fitting {self.preset.value} on {' + '.join(recordings)} ...")

    def recordings(self) -> list[str]:
        """What Fit trains on: Train on, Also train on, then the added ones (each once)."""
        chosen = [self.train_on.value, self.also_train_on.value] + self.added
        return list(dict.fromkeys(r for r in chosen if r not in (NO_EXTRA, NO_RECORDING)))

    def _add(self, event) -> None:
        name = self.also_train_on.value if self.also_train_on.value != NO_EXTRA else self.train_on.value
        if name not in self.lab.recordings:
            raise ValueError("no recording to add: pick one in 'Also train on'")
        if name not in self.added:
            self.added.append(name)
        self._show_added()

    def _clear(self, event) -> None:
        self.added.clear()
        self._show_added()

    def _show_added(self) -> None:
        set_content(self.added_view, f"also training on: {', '.join(self.added)}" if self.added else "")

    def refresh(self, snap: Snapshot) -> None:
        job = last_job(self.lab, "fit")
        show_job(self.progress, job)
        if job is not None and not job.active:
            set_content(self.state, f"**{job.message}**" if job.status == "done"
                        else f"{job.label}: {job.status} {job.message}")

    def catalogue_changed(self, snap: Snapshot) -> None:
        recs = list(self.lab.recordings)
        names = recs or [NO_RECORDING]
        set_options(self.train_on, names, names[-1])
        set_options(self.also_train_on, [NO_EXTRA] + recs, NO_EXTRA)
        self.added = [r for r in self.added if r in self.lab.recordings]
        self._show_added()
        rows = ["| readout | units | NMSE | trained on | behaviours |", "|---|---:|---:|---|---|"]
        for m in self.lab.models.values():
            d = m.describe()
            nmse = "?" if d["nmse"] is None else f"{d['nmse']:.4f}"
            behaviours = ", ".join(m.esn.annotations.get("behaviours", [])) or "-"
            rows.append(f"| {d['name']} | {d['size']} | {nmse} | {d['recording'] or '?'} | {behaviours} |")
        set_content(self.table, "\n".join(rows) if len(rows) > 2 else "_no fitted readouts yet_")
