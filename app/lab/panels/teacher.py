"""The "Teacher (INASY)" panel: learn live (continuing or from scratch), its learning curve,
saving and loading teachers."""

from __future__ import annotations

import numpy as np
import viser
import viser.uplot as vu

from app.lab.host import Host, Panel
from app.lab.snapshot import Snapshot

NO_TEACHER = "(no saved teachers)"


class TeacherPanel(Panel):
    def __init__(self, host: Host):
        super().__init__(host)
        gui, guard = host.gui, host.guard
        with gui.add_folder("Teacher (INASY)", expand_by_default=False):
            self.scratch = gui.add_checkbox("From scratch", initial_value=False)
            self.learn = gui.add_button("Learn", icon=viser.Icon.SCHOOL)
            self.learn.on_click(guard(lambda e: self.lab.start_learning(from_scratch=self.scratch.value)))
            self.stop_learning = gui.add_button("Stop learning")
            self.stop_learning.on_click(guard(lambda e: self.lab.stop_learning()))
            self.curve = gui.add_uplot(
                data=(np.zeros(2), np.zeros(2), np.zeros(2)),
                series=(vu.Series(label="k steps"), vu.Series(label="collisions/1000", stroke="#d62728", width=1.5),
                        vu.Series(label="captures/1000", stroke="#2ca02c", width=1.5)),
                scales={"x": vu.Scale(time=False, auto=True), "y": vu.Scale(auto=True)},
                title="Learning curve", aspect=2.2)
            self.name = gui.add_text("Teacher name", initial_value="teacher")
            self.save = gui.add_button("Save teacher", icon=viser.Icon.DEVICE_FLOPPY)
            self.save.on_click(guard(self._save))
            self.pick = gui.add_dropdown("Saved teachers", [NO_TEACHER])
            self.load = gui.add_button("Load teacher")
            self.load.on_click(guard(self._load))
        self._rows = -1

    def _save(self, event) -> None:
        path = self.lab.save_teacher(self.name.value)
        self.host.notify(getattr(event, "client", None), "Teacher saved", str(path))

    def _load(self, event) -> None:
        name = self.pick.value
        if name == NO_TEACHER:
            raise ValueError("no saved teacher to load")
        self.lab.load_teacher(name).result(10)
        self.host.notify(getattr(event, "client", None), "Teacher loaded", name)

    def draw(self, snap: Snapshot) -> None:
        """Update the learning curve (at the plots' rate, only when it has a new row)."""
        c = snap.curve
        if len(c) == self._rows or not len(c):
            return
        self._rows = len(c)
        c2 = c if len(c) >= 2 else np.vstack([np.zeros((1, 3)), c])
        self.curve.data = (c2[:, 0], c2[:, 1], c2[:, 2])

    def catalogue_changed(self, snap: Snapshot) -> None:
        teachers = self.lab.teacher_names() or [NO_TEACHER]
        if tuple(self.pick.options) != tuple(teachers):
            self.pick.options = teachers
