"""Several behaviours in the lab, in a real headless Chromium: record two behaviours, fit one
readout, drive with RECNA, switch its behaviour in the page, and the wall it keeps changes side."""

from __future__ import annotations

import pytest

from tests.lab_helpers import ARTIFACTS, lab_in_browser, lab_threads, open_lab_page, wait_for
from tests.test_lab_behaviours import left_nearer

pytestmark = pytest.mark.browser


def test_switch_behaviour_in_a_browser(tmp_path):
    with lab_in_browser(tmp_path) as (core, server, dash, ctx):
        page = open_lab_page(ctx, server, folders=("Demonstrations", "RECNA"))
        dash.record.steps.value = 4000
        dash.record.label_samples.value = 0
        for side in ("left", "right"):
            dash.record.behaviour.value = f"follow-{side}"
            before = set(core.recordings)
            page.get_by_role("button", name="Record", exact=True).click()
            wait_for(lambda: set(core.recordings) - before, timeout=60, what=f"the follow-{side} recording")
        page.get_by_text("follow-right:80", exact=False).first.wait_for(timeout=20000)   # listed with its behaviour
        left, right = sorted(core.recordings)
        wait_for(lambda: right in dash.fit.also_train_on.options, what="both recordings offered")
        dash.fit.preset.value = "custom"
        dash.fit.size.value = 150
        dash.fit.seed.value = 2
        dash.fit.fit_to.value = "commanded turns"
        dash.fit.train_on.value = left
        dash.fit.also_train_on.value = right
        page.get_by_role("button", name="Fit", exact=True).click()
        wait_for(lambda: core.models, timeout=60, what="one readout of both behaviours")
        page.get_by_text("follow-left:80, follow-right:80", exact=False).first.wait_for(timeout=20000)
        wait_for(lambda: dash.drive.readout.value in core.models, what="readout listed")
        page.get_by_role("button", name="Drive with: RECNA").click()
        wait_for(lambda: core.snapshot().behaviour == "follow-left:80", what="RECNA driving as follow-left")
        as_left = left_nearer(core)
        core.play().result(5)
        # the Drive panel's behaviour selector, chosen in the page
        select = page.locator(f"[id='{dash.drive.behaviour._impl.uuid}']")   # the Select's input
        select.click()
        page.get_by_role("option", name="follow-right:80").click()
        wait_for(lambda: core.snapshot().behaviour == "follow-right:80", what="the switch from the page")
        page.wait_for_timeout(1000)
        page.screenshot(path=str(ARTIFACTS / "lab-behaviours-switched.png"), full_page=True)
        as_right = left_nearer(core)
        assert as_left > 0.7 and as_right < 0.3, (as_left, as_right)   # the wall changed side
        ctx.close()
    assert lab_threads() == []
