"""The live study in a real browser: headless Chromium, driven by Selenium,
plays whole participants on `affcore study serve` and checks what the
engine kept.

    AFFCORE_BIN=target/debug/affcore python -m pytest -q browser

Needs Debian's `chromium`, `chromium-driver` and `espeak-ng`, and `selenium`
and `scikit-image` from PyPI. The camera is a real photograph of a face
(scikit-image's `astronaut`, made into a Y4M video), the microphone speech
from espeak-ng, through Chromium's fake media devices.
With AFFCORE_SCREENSHOTS=DIR each page's screenshot is written there (the
docs' images come from such a run); with AFFCORE_TIMINGS=FILE, how long
after the engine made the offer that ends a reaction window the page
showed it.
"""

import json
import os
import pathlib
import subprocess
import tempfile
import time
import urllib.request

import pytest
from selenium import webdriver
from selenium.webdriver.common.by import By
from selenium.webdriver.support import expected_conditions as EC
from selenium.webdriver.support.ui import WebDriverWait

ROOT = pathlib.Path(__file__).resolve().parent.parent
BIN = os.environ.get("AFFCORE_BIN", str(ROOT / "target" / "debug" / "affcore"))
SCENARIO = ROOT / "tests" / "data" / "live-study-small.toml"
SHOTS = os.environ.get("AFFCORE_SCREENSHOTS")
TIMINGS = os.environ.get("AFFCORE_TIMINGS")


@pytest.fixture(scope="module")
def study():
    """A server on a free loopback port, its pages' addresses and folders."""
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="affcore-live-"))
    urls = tmp / "urls.json"
    log = open(tmp / "server.log", "w")
    server = subprocess.Popen(
        [BIN, "study", "serve", str(SCENARIO), "--addr", "127.0.0.1:0", "--data", str(tmp / "data"),
         "--out", str(tmp / "run"), "--urls", str(urls), "--threads", "2", "--live", "127.0.0.1:0"],
        stdout=log, stderr=subprocess.STDOUT, cwd=ROOT)
    deadline = time.time() + 600
    while not urls.exists():
        if server.poll() is not None:
            raise AssertionError("the server stopped: " + (tmp / "server.log").read_text())
        if time.time() > deadline:
            server.kill()
            raise AssertionError("no server after 10 minutes")
        time.sleep(0.5)
    info = json.loads(urls.read_text())
    info.update(tmp=tmp, server=server, log=tmp / "server.log")
    yield info
    if server.poll() is None:
        server.kill()
        server.wait()
    log.close()


@pytest.fixture(scope="module")
def media():
    """The fake camera (a photograph of a face) and microphone (speech)."""
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="affcore-media-"))
    video, empty, speech = tmp / "face.y4m", tmp / "empty.y4m", tmp / "speech.wav"
    write_face_video(video)
    write_face_video(empty, face=False)
    subprocess.run(["espeak-ng", "-w", str(speech), "I am quite excited to play this game with you, NICO."],
                   check=True)
    return {"face": (video, speech), "no_face": (empty, speech)}


def write_face_video(path, width=640, height=480, face=True):
    """scikit-image's astronaut (or, without `face`, an empty grey room),
    scaled into a 640 x 480 frame: one frame of YUV4MPEG2 (C420jpeg, BT.601
    full range) that Chromium loops."""
    import numpy as np
    from skimage import data

    frame = np.full((height, width, 3), 128.0)
    if face:
        photo = data.astronaut().astype(np.float64)
        side = height
        rows = (np.arange(side) * photo.shape[0] / side).astype(int)
        cols = (np.arange(side) * photo.shape[1] / side).astype(int)
        left = (width - side) // 2
        frame[:, left:left + side] = photo[rows][:, cols]
    r, g, b = frame[..., 0], frame[..., 1], frame[..., 2]
    y = 0.299 * r + 0.587 * g + 0.114 * b
    u = 128 - 0.168736 * r - 0.331264 * g + 0.5 * b
    v = 128 + 0.5 * r - 0.418688 * g - 0.081312 * b
    sub = lambda p: p.reshape(height // 2, 2, width // 2, 2).mean(axis=(1, 3))
    planes = [np.clip(np.rint(p), 0, 255).astype(np.uint8).tobytes() for p in (y, sub(u), sub(v))]
    with open(path, "wb") as f:
        f.write(f"YUV4MPEG2 W{width} H{height} F15:1 Ip A1:1 C420jpeg\n".encode())
        f.write(b"FRAME\n" + b"".join(planes))


def browser(media=None):
    """Headless Chromium; with `media` (video, speech), those play as the
    camera and the microphone and the permission is granted; without, the
    permission is refused."""
    options = webdriver.ChromeOptions()
    flags = ["--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1100,1300",
             "--use-fake-device-for-media-stream"]
    if media:
        flags += ["--use-fake-ui-for-media-stream", f"--use-file-for-fake-video-capture={media[0]}",
                  f"--use-file-for-fake-audio-capture={media[1]}"]
    for flag in flags:
        options.add_argument(flag)
    binary = os.environ.get("CHROMIUM", "/usr/bin/chromium")
    if os.path.exists(binary):
        options.binary_location = binary
    service = webdriver.ChromeService(executable_path=os.environ.get("CHROMEDRIVER", "/usr/bin/chromedriver"))
    driver = webdriver.Chrome(options=options, service=service)
    driver.set_page_load_timeout(30)
    return driver


def shot(driver, name):
    if SHOTS:
        pathlib.Path(SHOTS).mkdir(parents=True, exist_ok=True)
        driver.save_screenshot(str(pathlib.Path(SHOTS) / f"live-study-{name}.png"))


def visible(driver, section, timeout=60):
    return WebDriverWait(driver, timeout).until(EC.visibility_of_element_located((By.ID, "stage-" + section)))


def text_of(driver, element_id):
    return driver.find_element(By.ID, element_id).text


def wait_offer(driver, round_, timeout=30):
    """Waits until offer `round_` is out and the buttons take an answer."""
    WebDriverWait(driver, timeout).until(
        lambda d: d.find_element(By.ID, "negotiation-status").text.startswith(f"Offer {round_}:")
        and d.find_element(By.ID, "accept").is_enabled())
    return int(text_of(driver, "offer-you"))


def fill_questionnaire(driver, rating, screenshot=None):
    visible(driver, "questionnaire")
    WebDriverWait(driver, 10).until(lambda d: d.find_elements(By.CSS_SELECTOR, "#questionnaire-form input"))
    names = sorted({e.get_attribute("name") for e in driver.find_elements(By.CSS_SELECTOR, "#questionnaire-form input")})
    # Submitting with items left out is refused on the page.
    driver.find_element(By.ID, "questionnaire-submit").click()
    assert "Please rate every item" in text_of(driver, "questionnaire-error")
    for name in names:
        driver.find_element(By.CSS_SELECTOR, f'input[name="{name}"][value="{rating}"]').click()
    if screenshot:
        driver.execute_script("window.scrollTo(0, 0)")
        shot(driver, screenshot)
    driver.find_element(By.ID, "questionnaire-submit").click()
    return names


def foxglove_topics(study, want, timeout=30):
    """Connects to the run's Foxglove live view and returns the topics it
    advertises once one starts with `want`."""
    from websockets.sync.client import connect

    log = study["log"].read_text()
    port = int(log.split("live view on ws://127.0.0.1:")[1].split()[0])
    topics = set()
    with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], open_timeout=10) as ws:
        deadline = time.time() + timeout
        while not any(t.startswith(want) for t in topics):
            assert time.time() < deadline, f"no {want} topic; advertised {sorted(topics)}"
            message = ws.recv(timeout=timeout)
            if isinstance(message, str):
                op = json.loads(message)
                if op.get("op") == "advertise":
                    topics.update(c["topic"] for c in op["channels"])
    return topics


def control(study, action):
    url = study["experimenter"].replace("/experimenter?", "/api/control?")
    request = urllib.request.Request(url, data=json.dumps({"action": action}).encode(),
                                     headers={"Content-Type": "application/json"}, method="POST")
    with urllib.request.urlopen(request, timeout=10) as reply:
        return json.load(reply)


def read_topics(recording, topics):
    """Every message on `topics` of a ROS 2 recording, decoded by the mcap
    package's ROS 2 decoder (none of the engine's code)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out = {t: [] for t in topics}
    with open(recording, "rb") as f:
        for _, channel, _, message in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=list(topics)):
            out[channel.topic].append(message)
    return out


def view(study):
    """The experimenter's view, as the engine publishes it."""
    url = study["experimenter"].replace("/experimenter?", "/api/view?")
    with urllib.request.urlopen(url, timeout=10) as reply:
        return json.load(reply)


def test_a_whole_participant_plays_the_papers_protocol_in_the_browser(study, media):
    driver = browser(media["face"])
    second = None
    try:
        driver.get(study["participant"])
        visible(driver, "consent")
        shot(driver, "consent")
        # A second participant's page while one is running: kept apart.
        # Its camera shows an empty room.
        second = browser(media["no_face"])
        second.get(study["participant"])
        visible(second, "refused")
        assert "another participant" in text_of(second, "refused-reason")
        # With consent to the camera and the microphone.
        driver.find_element(By.ID, "consent-recording").click()
        driver.find_element(By.ID, "consent-go").click()
        visible(driver, "rules")
        assert "NICO watches and listens" in text_of(driver, "mode")
        WebDriverWait(driver, 10).until(lambda d: "100 points" in text_of(d, "says"))
        # Before the introduction the page only looks: the participant sees
        # that NICO can see them (and the models are warm).
        WebDriverWait(driver, 60).until(lambda d: "NICO sees your face" in text_of(d, "sees"))
        shot(driver, "rules")
        # The Foxglove live view keeps working beside the study: the
        # participant's sessions are advertised as they begin.
        topics = foxglove_topics(study, "/session/p00_introduction/")
        assert "/session/p00_introduction/nico/text_to_speech/say" in topics, sorted(topics)
        driver.find_element(By.ID, "ready").click()
        visible(driver, "introduction")
        shot(driver, "introduction")
        visible(driver, "negotiation")
        first = wait_offer(driver, 1)
        assert 0 <= first <= 20 and first % 5 == 0, first
        assert f"I offer you {first} points" in text_of(driver, "says")
        assert "Negotiation 1 of 2" in text_of(driver, "negotiation-title")
        shot(driver, "offer")
        # Reject with the keyboard; NICO asks why and watches, then offers again.
        # Every status the page shows from now (the watch window is short,
        # and a page busy with the camera may show it between two polls).
        driver.execute_script("""
            window.statuses = [];
            new MutationObserver(() => statuses.push(document.getElementById("negotiation-status").textContent))
                .observe(document.getElementById("negotiation-status"), {childList: true, characterData: true, subtree: true});
        """)
        driver.find_element(By.TAG_NAME, "body").send_keys("r")
        WebDriverWait(driver, 10).until(
            lambda d: any("NICO is listening" in t for t in d.execute_script("return window.statuses")))
        second_offer = wait_offer(driver, 2)
        # How long after the engine made the offer at the end of the
        # reaction window it was on the page (AFFCORE_TIMINGS=FILE keeps it;
        # a figure, not a test).
        if TIMINGS:
            lags = [s["lag_ms"] for s in driver.execute_script("return window.affcoreShown")
                    if s["type"] == "offer" and s.get("round") == 2]
            pathlib.Path(TIMINGS).write_text(json.dumps({"offer_after_the_window_ms": lags[0]}) + "\n")
        # The page reloaded mid-negotiation: the session resumes where it was.
        driver.refresh()
        visible(driver, "negotiation")
        assert wait_offer(driver, 2) == second_offer
        driver.find_element(By.ID, "accept").click()
        first_items = fill_questionnaire(driver, 4)
        assert len(first_items) == 40
        visible(driver, "negotiation")
        WebDriverWait(driver, 10).until(lambda d: "Negotiation 2 of 2" in text_of(d, "negotiation-title"))
        wait_offer(driver, 1)
        driver.find_element(By.TAG_NAME, "body").send_keys("a")
        fill_questionnaire(driver, 2, screenshot="questionnaire")
        visible(driver, "debriefing")
        pseudonym = text_of(driver, "debrief-id")
        assert pseudonym.startswith("P-") and len(pseudonym) == 8, pseudonym
        shot(driver, "debriefing")
        # The experimenter's page sees them complete.
        experimenter = browser()
        try:
            experimenter.get(study["experimenter"])
            # The participant's state, their camera's counts and the last
            # face's arousal-valence while they read the debriefing.
            WebDriverWait(experimenter, 10).until(lambda d: "debriefing" in text_of(d, "c-stage"))
            assert "camera on" in text_of(experimenter, "c-senses"), text_of(experimenter, "c-senses")
            shot(experimenter, "experimenter")
            driver.find_element(By.ID, "finish").click()
            visible(driver, "done")
            WebDriverWait(experimenter, 10).until(
                lambda d: "complete" in d.find_element(By.ID, "participants").text)
            # The participant who left is not shown as the current one (the
            # waiting page's participant may already be).
            WebDriverWait(experimenter, 10).until(
                lambda d: not d.find_element(By.ID, "current").is_displayed()
                or pseudonym not in text_of(d, "c-id"))
            # Without the key the experimenter's page is refused.
            experimenter.get(study["experimenter"].split("?")[0])
            assert "experimenter's key" in experimenter.page_source
        finally:
            experimenter.quit()
        # The second page gets its turn once the first is done. No face in
        # view: the page asks the participant to face the camera, and its
        # chunks are missing ones.
        visible(second, "consent", timeout=20)
        second.find_element(By.ID, "consent-recording").click()
        second.find_element(By.ID, "consent-go").click()
        visible(second, "rules")
        assert "NICO watches and listens" in text_of(second, "mode")
        WebDriverWait(second, 60).until(lambda d: "cannot see your face" in text_of(d, "sees"))
        second.find_element(By.ID, "ready").click()
        WebDriverWait(second, 30).until(lambda d: view(study)["current"]["perception"]["chunks"] >= 2)
        # The camera is unplugged: the page tells the engine and the
        # participant; the robot goes on from the answers.
        second.execute_script("""
            for (const t of Senses.tracks) if (t.kind === "video") t.dispatchEvent(new Event("ended"));
        """)
        WebDriverWait(second, 10).until(lambda d: "video ended" in text_of(d, "sees"))
        assert "answers alone" in text_of(second, "sees")
        WebDriverWait(second, 10).until(lambda d: not view(study)["current"]["perceiving"])
        assert control(study, "abort") == {"ok": True}
        visible(second, "interrupted", timeout=20)
        # A third participant's browser refuses the camera: the robot plays
        # from the answers alone, and the page says why.
        third = browser()
        try:
            third.get(study["participant"])
            visible(third, "consent", timeout=20)
            third.find_element(By.ID, "consent-recording").click()
            third.find_element(By.ID, "consent-go").click()
            visible(third, "rules")
            WebDriverWait(third, 10).until(lambda d: "NotAllowedError" in text_of(d, "mode"))
            assert "answers alone" in text_of(third, "mode")
        finally:
            third.quit()
    finally:
        driver.quit()
        if second:
            second.quit()

    assert control(study, "end") == {"ok": True}
    assert study["server"].wait(timeout=60) == 0, study["log"].read_text()
    data = study["tmp"] / "data"
    records = json.loads((data / "participants.json").read_text())
    done = [p for p in records["participants"] if p["status"] == "complete"]
    assert len(done) == 1, records
    p = done[0]
    assert p["id"] == pseudonym
    assert len(p["negotiations"]) == 2 and len(p["questionnaires"]) == 2
    assert p["negotiations"][0]["rejections"] == 1
    # The page shows the offer as NICO says it, in whole bonbons.
    assert 5 * round(p["negotiations"][0]["offers"][0] / 5) == first
    assert {q["condition"] for q in p["questionnaires"]} == {"baseline", p["group"]}
    # The second participant (no face in view, then the camera unplugged)
    # was aborted, the third (the camera refused) stopped by the end: both
    # kept, interrupted, with nothing perceived.
    others = [q for q in records["participants"] if q["id"] != pseudonym]
    assert [q["status"] for q in others] == ["interrupted", "interrupted"]
    empty, refused = (q["perception"] for q in others)
    assert others[0]["consent_recording"] and empty["microphone"] and not empty["camera"], empty
    assert "video ended" in empty["device_error"]
    assert empty["chunks"] >= 2 and empty["faces"] == 0 and empty["perceived"] == 0, empty
    assert others[1]["consent_recording"] and not refused["camera"], refused
    assert "NotAllowedError" in refused["device_error"] and refused["chunks"] == 0
    # The first participant's camera and microphone: faces found in the
    # chunks, speech heard, chunks perceived by the robot.
    seen = p["perception"]
    assert seen["camera"] and seen["microphone"], seen
    assert seen["chunks"] > 0 and seen["refused"] == 0, seen
    assert seen["faces"] > 0 and seen["voiced"] > 0 and seen["perceived"] > 0, seen
    assert p["mood_after_introduction"] is not None
    rows = (data / "questionnaires.csv").read_text().splitlines()
    assert len(rows) == 1 + 80
    negotiations = (data / "negotiations.csv").read_text().splitlines()
    # The first participant's two, and the second's if the abort came
    # after their introduction (kept, aborted).
    assert len(negotiations) == 1 + sum(len(q["negotiations"]) for q in records["participants"])
    assert sum(line.count(",aborted,") for line in negotiations) == len(others[0]["negotiations"])
    report = (data / "report.md").read_text()
    assert "Table V" in report and "## Questionnaires" in report
    # NICO's commands: every angle within the joint limits.
    limits = json.loads((ROOT / "config" / "nico-joint-limits.json").read_text())
    lines = [json.loads(line) for line in (data / "nico-commands.jsonl").read_text().splitlines()]
    assert any(c["topic"].endswith("say") for c in lines)
    moves = [c["msg"] for c in lines if c["topic"].endswith("setAngle")]
    assert moves
    for m in moves:
        low, high = limits["motors"][m["param1"]]["angle_limit"]
        assert low <= m["param2"] <= high and 0 < m["param3"] <= 1, m
    # The participant's recording is a complete MCAP file.
    recording = data / p["recording"]
    assert recording.read_bytes()[:8] == b"\x89MCAP0\r\n"
    try:
        from mcap.reader import make_reader
    except ImportError:
        return
    with open(recording, "rb") as f:
        summary = make_reader(f).get_summary()
        assert summary.statistics.message_count > 0
    # What the page sent is in it, read by the robotics tools' readers:
    # faces with their expressions on the circumplex, their crops, the
    # audio; and the robot perceived features from them.
    got = read_topics(recording, ["/participant/sensed", "/participant/face/image", "/participant/camera",
                                  "/session/p00_introduction/perception"])
    sensed = got["/participant/sensed"]
    assert len(sensed) == seen["chunks"], (len(sensed), seen)
    faces = [m for m in sensed if m.face]
    assert len(faces) == seen["faces"]
    for m in faces:
        assert len(m.probabilities) == 7 and abs(sum(m.probabilities) - 1) < 1e-6
        assert -1 <= m.affect.arousal <= 1 and -1 <= m.affect.valence <= 1
        assert 0.5 <= m.score <= 1 and len(m.bounds) == 4
    assert all(m.sample_rate > 0 and len(m.samples) > 0 for m in sensed)
    frames = got["/participant/camera"]
    assert len(frames) == len(sensed) and all(f.format == "jpeg" and bytes(f.data[:2]) == b"\xff\xd8" for f in frames)
    images = got["/participant/face/image"]
    assert len(images) == len(faces) and all((i.width, i.height, i.encoding) == (64, 64, "mono8") for i in images)
    perceived = [m for m in got["/session/p00_introduction/perception"] if m.chunk == 0]
    assert perceived, "the introduction perceived no chunk"
    # The chunks with a face and a voice, as a folder `affcore mccnn train`
    # reads, labelled with the face's arousal-valence.
    export = study["tmp"] / "export"
    done = subprocess.run([BIN, "study", "export", "--data", str(data), "--out", str(export)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    speaking = [m for m in faces if m.rms >= 0.01]
    rows = (export / "labels.csv").read_text().splitlines()
    assert rows[0] == "clip,actor,arousal,valence,audio,frames"
    assert len(rows) == 1 + len(speaking) and speaking, (rows, len(speaking))
    for row in rows[1:]:
        clip, actor, arousal, valence, audio, frames = row.split(",")
        assert actor == pseudonym and (export / audio).is_file() and len(list((export / frames).iterdir())) == 12
        assert -1 <= float(arousal) <= 1 and -1 <= float(valence) <= 1
