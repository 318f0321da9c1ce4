"""The "Worlds" panel: switch between E1-E4 and uploaded worlds; upload a world file."""

from __future__ import annotations

import viser

from app.lab.host import Host, Panel, set_options
from app.lab.snapshot import Snapshot


class WorldsPanel(Panel):
    def __init__(self, host: Host):
        super().__init__(host)
        gui, guard = host.gui, host.guard
        with gui.add_folder("Worlds", expand_by_default=False):
            self.pick = gui.add_dropdown("World", list(self.lab.worlds),
                                         initial_value=self.lab.catalogue.key_of(self.lab.sim.world))
            self.switch = gui.add_button("Switch world", icon=viser.Icon.MAP)
            self.switch.on_click(guard(lambda e: self.lab.set_world(self.pick.value)))
            self.upload = gui.add_upload_button("Upload world (.json)", icon=viser.Icon.UPLOAD,
                                                mime_type="application/json")
            self.upload.on_upload(guard(self._upload))
        self._world_version = -1

    def _upload(self, event) -> None:
        f = self.upload.value
        key = self.lab.add_world_bytes(bytes(f.content), f.name)
        self.catalogue_changed(None)
        self.pick.value = key
        self.lab.set_world(key)
        self.host.notify(getattr(event, "client", None), "World loaded", f"{f.name} as {key}")

    def refresh(self, snap: Snapshot) -> None:
        if snap.world_version != self._world_version:       # the lab switched: show where it runs
            self._world_version = snap.world_version
            self.catalogue_changed(snap)
            key = self.lab.catalogue.key_of(snap.world)
            if self.pick.value != key:
                self.pick.value = key

    def catalogue_changed(self, snap: Snapshot | None) -> None:
        worlds = list(self.lab.worlds)
        set_options(self.pick, worlds, worlds[0])
