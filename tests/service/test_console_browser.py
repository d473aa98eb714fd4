"""The operator console in a real headless Chromium (Debian's `chromium`, driven by Playwright), against a
real daemon: a goal from the form, the robot on the map, a help request in the inbox answered "partial 3",
the mission completed with its tree, a second page finding the request gone, the token sign-in, a
daemon restart the page rides out (its stream resumes after the last event it saw).

No browser is downloaded: Playwright drives the system's Chromium (`AMRORCH_CHROMIUM`, else `chromium` on
PATH). A missing browser fails these tests; it is not a reason to skip them. Screenshots go to
`AMRORCH_CONSOLE_SCREENSHOTS` when set (docs/ for the README), else to the test's temporary folder.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import socket
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from playwright.sync_api import Browser, Page, expect, sync_playwright

from tests.service.conftest import GOAL, start_daemon

TOKEN = "console-token-0123456789"


def chromium_path() -> str:
    """The system Chromium, or a test failure that says how to install it."""
    found = os.environ.get("AMRORCH_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
    if not found:
        pytest.fail(
            "no Chromium for the console's browser tests: `apt-get install -y chromium` (or set AMRORCH_CHROMIUM)"
        )
    return found


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    with sync_playwright() as p:
        launched = p.chromium.launch(
            executable_path=chromium_path(), args=["--no-sandbox", "--autoplay-policy=no-user-gesture-required"]
        )
        yield launched
        launched.close()


@pytest.fixture
def shots(tmp_path) -> Path:
    folder = Path(os.environ.get("AMRORCH_CONSOLE_SCREENSHOTS") or tmp_path)
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def _page(browser: Browser, url: str, width: int = 1280, height: int = 800) -> Page:
    page = browser.new_context(viewport={"width": width, "height": height}, base_url=url).new_page()
    page.on("pageerror", lambda exc: pytest.fail(f"a script error in the console: {exc}"))
    return page


def _robot_x(page: Page) -> float:
    return float(page.locator('[data-robot="idmind"]').get_attribute("data-x") or "nan")


def _submit_goal(page: Page) -> None:
    page.goto("/#/goal")
    form = page.locator("#goal-form")
    form.locator('[name="mission_id"]').fill("no spaces please")
    form.locator('[name="orders.0.component"]').select_option("box_1")
    form.locator('[name="orders.0.destination"]').select_option("workstation_1")
    form.locator('[name="orders.0.quantity"]').fill("6")
    form.locator('[name="orders.0.priority"]').select_option("HighPriority")
    form.locator('[name="orders.0.time_constraint"]').select_option("TightSchedule")
    form.get_by_role("button", name="Submit goal").click()
    # The server's 422 stands beside the field it names; nothing was accepted.
    expect(page.locator('[data-error-for="mission_id"]')).to_contain_text("String should match pattern")
    form.locator('[name="mission_id"]').fill("six")
    form.get_by_role("button", name="Submit goal").click()
    expect(page.locator("#new-mission")).to_have_text("six")
    expect(page.locator('[data-error-for="mission_id"]')).to_have_text("")


@pytest.mark.slow
@pytest.mark.parametrize("running", [{"fleet.source": "sim:case_4_1", "fleet.pace": 20.0}], indirect=True)
def test_goal_map_inbox_partial_answer_and_a_completed_mission_in_the_browser(running, browser, shots):
    watcher = _page(browser, running.url)  # live: map, then the inbox an answer elsewhere empties
    watcher.goto("/#/map")
    expect(watcher.locator('[data-location="warehouse_1"]')).to_be_visible()
    expect(watcher.locator('[data-robot="idmind"]')).to_be_visible()
    start_x = _robot_x(watcher)

    operator = _page(browser, running.url)
    _submit_goal(operator)
    expect(operator.locator("#badge")).to_have_text("1", timeout=60_000)
    # The marker followed the robot from the dock to warehouse_1, where box_1 is missing.
    assert abs(_robot_x(watcher) - start_x) > 1.0

    stale_context = browser.new_context(viewport={"width": 1280, "height": 800}, base_url=running.url)
    stale_context.route("**/events/stream**", lambda route: route.abort())  # sees no live update
    stale = stale_context.new_page()
    stale.goto("/#/inbox")
    watcher.goto("/#/inbox")
    operator.goto("/#/inbox")
    card = operator.locator('[data-request="six-h1"]')
    expect(card).to_be_visible()
    for text in ("box_1", "warehouse_1", "Shelf", "12", "Parts per box", "10", "Quantity", "6", "ObjectNotFound"):
        expect(card).to_contain_text(text)
    expect(card.locator("[data-action]")).to_have_count(5)
    operator.screenshot(path=str(shots / "console-inbox.png"))
    card.locator('[data-action="change_destination"]').click()
    expect(card.locator('select[name="destination"] option')).not_to_have_count(0)
    card.locator('[data-action="partial"]').click()
    card.locator('input[name="quantity"]').fill("3")
    expect(watcher.locator('[data-request="six-h1"]')).to_be_visible()
    card.get_by_role("button", name="Send partial").click()
    expect(card).to_have_count(0)
    expect(watcher.locator('[data-request="six-h1"]')).to_have_count(0, timeout=2_000)  # answered elsewhere

    stale_card = stale.locator('[data-request="six-h1"]')
    stale_card.locator('[data-action="confirm"]').click()
    expect(stale.locator("#toast")).to_contain_text("answered this request already")
    expect(stale_card).to_have_count(0)
    stale_context.close()

    watcher.goto("/#/map")
    expect(watcher.locator('[data-robot="idmind"]')).to_be_visible()
    xs = []
    for _ in range(20):
        xs.append(_robot_x(watcher))
        if len(set(xs)) > 2:
            break
        time.sleep(0.5)
    assert len(set(xs)) > 2, f"the marker did not move: {xs}"
    watcher.screenshot(path=str(shots / "console-map.png"))

    operator.goto("/#/mission/six")
    expect(operator.locator("#mission-state-badge")).to_have_text("completed", timeout=180_000)
    expect(operator.locator('.node[data-path="MainTree/Mission"]')).to_have_attribute("data-status", "SUCCESS")
    expect(operator.locator('.node[data-path="MainTree/Mission/MissionComplete"]')).to_have_attribute(
        "data-status", "SUCCESS"
    )
    expect(operator.locator(".failure")).to_contain_text("CallHelp")
    expect(operator.locator(".failure code.rule")).to_have_text("Table2Rule6")
    expect(operator.locator("main")).to_contain_text("operator console answered six-h1: partial")
    operator.screenshot(path=str(shots / "console-mission.png"), full_page=True)

    operator.goto("/#/history")  # the dashboard: counters from /metrics, success rate from the history
    expect(operator.locator('[data-chart="missions"] [data-bar="completed"]')).to_have_attribute("data-value", "1")
    expect(operator.locator('[data-chart="failures"] [data-bar="ObjectNotFound"]')).to_have_attribute("data-value", "1")
    expect(operator.locator('[data-chart="recoveries"] [data-bar="CallHelp"]')).to_have_attribute("data-value", "1")
    operator.screenshot(path=str(shots / "console-history.png"))


@pytest.mark.parametrize("running", [{"http.token": TOKEN, "workers.count": 0}], indirect=True)
def test_token_sign_in_stores_the_token_and_a_wrong_one_is_refused(running, browser):
    page = _page(browser, running.url)
    page.goto("/")
    dialog = page.locator("#login")
    expect(dialog).to_be_visible()
    page.fill("#token-input", "not-the-token")
    page.get_by_role("button", name="Sign in").click()
    expect(page.locator("#login-error")).to_contain_text("not the daemon's")
    page.fill("#token-input", TOKEN)
    page.get_by_role("button", name="Sign in").click()
    expect(dialog).to_be_hidden()
    expect(page.locator("main")).to_contain_text("No robot needs help right now.")
    assert page.evaluate("localStorage.getItem('amrorch.token')") == TOKEN
    page.reload()
    expect(page.locator("main")).to_contain_text("No robot needs help right now.")
    expect(dialog).to_be_hidden()
    expect(page.locator("#live")).to_have_text("live")


@pytest.mark.parametrize("running", [{"workers.count": 0}], indirect=True)
@pytest.mark.parametrize("width", [768, 1280])
def test_every_page_fits_a_tablet_and_a_laptop_without_sideways_scrolling(running, browser, width):
    page = _page(browser, running.url, width=width, height=1024 if width == 768 else 800)
    for route, text in (("inbox", "Operator inbox"), ("missions", "Missions"), ("map", "Fleet map"),
                        ("goal", "New goal"), ("history", "History")):  # fmt: skip
        page.goto(f"/#/{route}")
        expect(page.locator("main h1")).to_have_text(text)
        assert page.evaluate("document.documentElement.scrollWidth") <= width, route


def test_the_page_survives_a_daemon_restart_and_its_stream_resumes(tmp_path, browser):
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    db_url = f"sqlite:///{tmp_path / 'log.db'}"
    daemon, thread = start_daemon(db_url, **{"http.port": port, "workers.count": 0})
    page = _page(browser, f"http://127.0.0.1:{port}")
    try:
        page.goto("/#/missions")
        expect(page.locator("#live")).to_have_text("live")
        httpx.post(f"http://127.0.0.1:{port}/goals", json=dict(GOAL, mission_id="before")).raise_for_status()
        expect(page.locator('a[href="#/mission/before"]')).to_be_visible()  # an event seen: Last-Event-ID is set
        assert page.evaluate("import('/console/js/live.js').then((m) => m.lastEventId())") is not None
        daemon.shutdown()
        thread.join(30)
        expect(page.locator("#live")).to_have_text("reconnecting…")
        daemon, thread = start_daemon(db_url, **{"http.port": port, "workers.count": 0})
        expect(page.locator("#live")).to_have_text("live", timeout=15_000)
        httpx.post(f"http://127.0.0.1:{port}/goals", json=dict(GOAL, mission_id="after-restart")).raise_for_status()
        # The resumed stream brings the new mission's GoalAccepted; the list refreshes without a reload.
        expect(page.locator('a[href="#/mission/after-restart"]')).to_be_visible(timeout=10_000)
    finally:
        daemon.shutdown()
        thread.join(30)


@pytest.mark.parametrize("running", [{"workers.count": 0}], indirect=True)
def test_history_runs_an_example_query_into_a_table_and_downloads_it(running, browser):
    page = _page(browser, running.url)
    page.goto("/#/history")
    page.get_by_role("button", name="listing-1").click()
    expect(page.locator("#sparql")).to_have_value(re.compile("SELECT \\?location"))
    result = page.locator("#sparql-result")
    expect(result.locator("th")).to_have_text(["location", "count"])
    expect(result.locator("tbody tr").first).to_be_visible()
    with page.expect_download() as csv:
        page.get_by_role("button", name="Download CSV").click()
    assert Path(csv.value.path()).read_text().splitlines()[0].strip() == "location,count"
    with page.expect_download() as js:
        page.get_by_role("button", name="Download JSON").click()
    assert json.loads(Path(js.value.path()).read_text())["head"]["vars"] == ["location", "count"]
    page.fill("#sparql", "SELECT nonsense")
    page.get_by_role("button", name="Run query").click()
    expect(page.locator("main .error")).to_contain_text("400")


@pytest.mark.slow
@pytest.mark.parametrize("running", [{"fleet.source": "sim:lab", "fleet.pace": 5.0}], indirect=True)
def test_mission_commands_and_a_robots_service_from_the_console(running, browser):
    """Priority, a new order (and a refused one), cancel, on the mission page; out of service and back on the map."""
    assert running.client.post("/goals", json={**GOAL, "mission_id": "ctl"}).status_code == 201
    page = _page(browser, running.url)
    page.goto("/#/mission/ctl")
    controls = page.locator("#mission-controls")
    expect(controls.locator("#priority-form")).to_be_visible()

    controls.locator('select[name="priority"]').select_option("HighPriority")
    controls.get_by_role("button", name="Set priority").click()
    expect(page.locator("main table").first).to_contain_text("HighPriority")
    assert running.client.get("/missions/ctl").json()["orders"][0]["priority"] == "HighPriority"

    form = controls.locator("#order-form")
    form.locator('[name="order_id"]').fill("o1")  # the mission has an o1: the server's 409 is shown
    form.get_by_role("button", name="Add order").click()
    expect(page.locator("#mission-command-error")).to_contain_text("o1")
    form = page.locator("#order-form")
    form.locator('[name="order_id"]').fill("o2")
    form.locator('[name="destination"]').select_option("workstation_2")
    form.get_by_role("button", name="Add order").click()
    expect(page.locator("main table").first).to_contain_text("o2")
    orders = running.client.get("/missions/ctl").json()["orders"]
    assert [(o["order_id"], o["destination"]) for o in orders] == [("o1", "workstation_1"), ("o2", "workstation_2")]

    page.get_by_role("button", name="Cancel mission…").click()
    page.locator('#cancel-form [name="reason"]').fill("shift over")
    page.get_by_role("button", name="Confirm cancel").click()
    expect(page.locator("#mission-state-badge")).to_have_text("cancelled", timeout=120_000)
    expect(page.locator("#mission-controls")).to_contain_text("No commands")

    page.goto("/#/map")
    page.locator('[data-robot="idmind"]').click()
    panel = page.locator(".robot-panel")
    panel.get_by_role("button", name="Take out of service").click()
    expect(panel).to_contain_text("no (NonCandidateForMission)")
    assert running.client.get("/robots/idmind").json()["in_service"] is False
    panel.get_by_role("button", name="Return to service").click()
    expect(panel.get_by_role("button", name="Take out of service")).to_be_visible()
    assert running.client.get("/robots/idmind").json()["in_service"] is True


@pytest.mark.parametrize("running", [{"workers.count": 0}], indirect=True)
def test_an_aborted_missions_request_is_answered_from_the_inbox_by_returning_its_robot(running, browser):
    from orchestrator.events import HelpRequested, MissionAborted, RobotStatusChanged
    from orchestrator.store import ANY_VERSION, open_store

    assert running.client.post("/goals", json={**GOAL, "mission_id": "gone"}).status_code == 201
    with open_store(running.db_url) as store:
        store.append("mission-gone", [HelpRequested("gone", "gone-h1", "mission aborted", ("reboot",))], ANY_VERSION)
        store.append("world", [RobotStatusChanged("idmind", "NonCandidateForMission", "aborted")], ANY_VERSION)
        store.append("mission-gone", [MissionAborted("gone", "no feasible plan")], ANY_VERSION)
    page = _page(browser, running.url)
    page.goto("/#/inbox")
    card = page.locator('[data-request="gone-h1"]')
    card.get_by_role("button", name="Return to service…").click()
    card.get_by_role("button", name="Yes, return it").click()
    expect(page.locator(".requests")).to_contain_text("No robot needs help right now.")
    answered = running.client.get("/operator/requests?state=answered").json()
    assert [r["request_id"] for r in answered] == ["gone-h1"]
