"""The world editor in a real headless Chromium: draw by clicking in the scene, save (download),
reload (upload), and drive the robot in the drawn world.

Launched as tests/test_lab_browser.py does (Debian /usr/bin/chromium through Python playwright).
In CI (CI=true) it must run; elsewhere it skips when chromium or playwright is missing.
Pixel positions of world points come from the browser's own camera (as it reports it to the
server) through app.lab.editor_panel.world_to_screen. Screenshots go to artifacts/.
"""

from __future__ import annotations

import re

import pytest

from tests.lab_helpers import ARTIFACTS, lab_in_browser, lab_threads, open_lab_page, wait_for

pytestmark = pytest.mark.browser

W, H = 800.0, 500.0
RECT = ((100.0, 100.0), (250.0, 200.0))
BOX = ((550.0, 80.0), (700.0, 160.0))       # drawn with a shift-drag
TARGET = (600.0, 350.0)
MOVE = 80.0
MOVED = (TARGET[0] - MOVE, TARGET[1])


def _near(a, b, tol=6.0):
    return all(abs(p - q) <= tol for p, q in zip(a, b))


def test_draw_save_reload_and_drive(tmp_path):
    from app.lab.camera import camera_for
    from app.lab.camera import world_to_screen
    from worlds import loads_world

    with lab_in_browser(tmp_path, speed=300.0, chromium={"accept_downloads": True}) as (core, server, dash, ctx):
        panel = dash.editor
        page = open_lab_page(ctx, server)
        client = wait_for(lambda: next(iter(server.get_clients().values()), None), what="a client")

        # open the tab and enter edit mode
        page.get_by_role("tab", name="Edit world").click()
        page.get_by_role("button", name="Edit world").click()
        wait_for(lambda: panel.active, what="edit mode")
        assert not core.playing
        panel.width.value, panel.height.value = W, H
        page.get_by_role("button", name="New empty world").click()
        wait_for(lambda: panel.editor.world.bounds == (0.0, 0.0, W, H), what="a new world")

        canvas = page.locator("canvas").first

        def framed():
            # the browser's camera frames the new world (as the server asked it to)
            cam = client.camera
            want, _, _ = camera_for((0, 0, W, H), cam.image_width, cam.image_height)
            return abs(cam.position[0] - want[0]) < 1 and abs(cam.position[2] - want[2]) < 1

        wait_for(framed, what="camera framing the new world")
        page.wait_for_timeout(800)

        def px(x, y):
            cam = client.camera
            box = canvas.bounding_box()
            u, v = world_to_screen(cam.position, cam.wxyz, cam.fov, cam.aspect, x, y)
            return box["x"] + u * box["width"], box["y"] + v * box["height"]

        # a rectangle obstacle by two clicks
        page.get_by_role("button", name="Rectangle", exact=True).click()
        wait_for(lambda: panel.tool == "Rectangle", what="rectangle tool")
        for corner in RECT:
            page.mouse.click(*px(*corner))
            page.wait_for_timeout(300)
        wait_for(lambda: len(panel.editor.world.entities) == 1, what="the rectangle")
        # a second one by a shift-drag
        page.keyboard.down("Shift")
        page.mouse.move(*px(*BOX[0]))
        page.mouse.down()
        page.mouse.move(*px(*BOX[1]), steps=8)
        page.mouse.up()
        page.keyboard.up("Shift")
        wait_for(lambda: len(panel.editor.world.entities) == 2, what="the shift-drag rectangle")
        # a target by a click
        page.get_by_role("button", name="Target", exact=True).click()
        wait_for(lambda: panel.tool == "Target", what="target tool")
        page.mouse.click(*px(*TARGET))
        wait_for(lambda: len(panel.editor.world.entities) == 3, what="the target")
        # select the first rectangle by clicking it
        page.get_by_role("button", name="Select", exact=True).click()
        wait_for(lambda: panel.tool == "Select", what="select tool")
        page.mouse.click(*px(175, 150))
        wait_for(lambda: panel.selection == 0, what="the rectangle selected")
        # move the target by dragging it (viser's node drag; one editor.move at release)
        page.mouse.move(*px(*TARGET))
        page.mouse.down()
        page.mouse.move(*px(TARGET[0] - MOVE, TARGET[1]), steps=10)
        page.wait_for_timeout(200)
        page.mouse.up()
        wait_for(lambda: _near(panel.editor.world.entities[2].geometry["coordinates"], MOVED),
                 what="the target dragged")
        assert panel.selection == 2
        page.wait_for_timeout(1000)
        page.screenshot(path=str(ARTIFACTS / "editor-1-drawn.png"))

        # save: the browser downloads the world file
        with page.expect_download(timeout=20000) as info:
            page.get_by_role("button", name="Save world").click()
        download = info.value
        saved_path = tmp_path / "downloaded.json"
        download.save_as(saved_path)
        saved = loads_world(saved_path.read_bytes(), str(saved_path))
        assert saved == panel.editor.world
        kinds = [e.kind for e in saved.entities]
        assert kinds == ["obstacle", "obstacle", "target"]
        assert _near(saved.entities[0].shape().bounds, RECT[0] + RECT[1])
        assert _near(saved.entities[1].shape().bounds, BOX[0] + BOX[1])
        assert _near(saved.entities[2].geometry["coordinates"], MOVED)
        assert core.store.files("worlds", ".json"), "kept in the lab folder"

        # start over, then reload the downloaded file through the upload button
        page.get_by_role("button", name="New empty world").click()
        wait_for(lambda: panel.editor.world.entities == (), what="an empty world")
        with page.expect_file_chooser() as chooser:
            page.get_by_role("button", name="Open world file (.json)").click()
        chooser.value.set_files(str(saved_path))
        wait_for(lambda: panel.editor.world == saved, what="the uploaded world in the editor")

        # leave edit mode: the lab runs in it
        page.get_by_role("button", name="Use this world").click()
        wait_for(lambda: core.sim.world == saved and core.playing, what="the lab in the drawn world")
        t0 = core.snapshot().t
        wait_for(lambda: core.snapshot().t > t0 + 60, what="steps in the new world")
        page.get_by_role("tab", name="Lab").click()            # the status line is on the lab's tab
        status = page.get_by_text(re.compile(r"step \d"))
        status.first.wait_for(timeout=10000)
        page.get_by_text(saved.name, exact=False).first.wait_for(timeout=10000)
        first = int(re.search(r"step ([\d,]+)", status.first.inner_text()).group(1).replace(",", ""))
        page.wait_for_timeout(1500)
        second = int(re.search(r"step ([\d,]+)", status.first.inner_text()).group(1).replace(",", ""))
        assert second > first, "the step counter advances in the drawn world"
        page.screenshot(path=str(ARTIFACTS / "editor-2-driving.png"))
        ctx.close()
    assert lab_threads() == []
