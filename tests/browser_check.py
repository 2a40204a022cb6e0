#!/usr/bin/env python3
"""browser_check: the pose page (GET /) and GET /v1/transforms.svg in a real
headless Chromium, driven over the DevTools protocol by a small WebSocket
client written here with the standard library (no node, no npm).

A dsond on a free port holds the demo figure, its morphs, the demo scene and
the pose preset (what `make run` ingests). The browser loads the page; the
test clicks a joint of the drawn skeleton (a real mouse event) to select a
bone, clicks the bone's rotation slider (real mouse events on the range
input, so the page's own input handler runs), picks a dial and a scene
instance in the page's selects, and each time compares the drawn joints'
screen positions with /v1/transforms for the query the page drew: one scale
and offset must map every joint of both views onto its world position
within a fraction of a pixel. It then opens /v1/transforms.svg itself and
checks the document, the joint titles and hovering. No console error and no
CSP violation may appear. Ends with "RESULT browser P F".

The browser is $DSOND_CHROMIUM, else chromium-headless-shell, else chromium
(Debian 12 packages; `make deps` installs chromium-headless-shell).
"""
import base64
import json
import os
import re
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DSOND = os.environ.get("DSOND_BIN", os.path.join(ROOT, "build", "dsond"))
DEMO = [
    ("/data/dsond/Demo/DemoFigure.dsf", "deploy/demo/DemoFigure.dsf"),
    ("/data/dsond/Demo/Morphs/DemoMorphs.dsf", "deploy/demo/DemoMorphs.dsf"),
    ("/Scenes/dsond/DemoScene.duf", "deploy/demo/DemoScene.duf"),
    ("/Presets/dsond/DemoWave.duf", "deploy/demo/DemoWave.duf"),
]
FIGURE = "/data/dsond/Demo/DemoFigure.dsf#DemoFigure"
INSTANCE = "/Scenes/dsond/DemoScene.duf#DemoFigure-1"
FOREARM = "/data/dsond/Demo/DemoFigure.dsf#l_forearm"
HAND = "/data/dsond/Demo/DemoFigure.dsf#l_hand"
DIAL = "/data/dsond/Demo/Morphs/DemoMorphs.dsf#LongArms"
TOLERANCE_PX = 0.6
DEADLINE = time.monotonic() + 55  # the whole check stays under a minute

passed = 0
failed = 0


def report(ok, name, detail=""):
    global passed, failed
    if ok:
        passed += 1
        print("ok   browser/" + name)
    else:
        failed += 1
        print("FAIL browser/" + name + (": " + detail if detail else ""))
    sys.stdout.flush()
    return ok


class WebSocket:
    """A WebSocket client (RFC 6455) of just what the DevTools protocol uses:
    text frames, sent masked, read unmasked, possibly fragmented; pings."""

    def __init__(self, url):
        parsed = urllib.parse.urlparse(url)
        self.sock = socket.create_connection((parsed.hostname, parsed.port), timeout=30)
        key = base64.b64encode(os.urandom(16)).decode()
        request = (
            "GET %s HTTP/1.1\r\nHost: %s:%d\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
            "Sec-WebSocket-Key: %s\r\nSec-WebSocket-Version: 13\r\n\r\n"
            % (parsed.path, parsed.hostname, parsed.port, key)
        )
        self.sock.sendall(request.encode())
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise RuntimeError("the browser closed the WebSocket handshake")
            head += chunk
        head, self.pending = head.split(b"\r\n\r\n", 1)
        if not head.startswith(b"HTTP/1.1 101"):
            raise RuntimeError("WebSocket handshake refused: " + head.decode(errors="replace"))

    def _read(self, count):
        while len(self.pending) < count:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise RuntimeError("the browser closed the WebSocket")
            self.pending += chunk
        data, self.pending = self.pending[:count], self.pending[count:]
        return data

    def _send_frame(self, opcode, payload):
        header = bytes([0x80 | opcode])
        length = len(payload)
        if length < 126:
            header += bytes([0x80 | length])
        elif length < 65536:
            header += bytes([0x80 | 126]) + struct.pack(">H", length)
        else:
            header += bytes([0x80 | 127]) + struct.pack(">Q", length)
        mask = os.urandom(4)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        self.sock.sendall(header + mask + masked)

    def send(self, text):
        self._send_frame(0x1, text.encode())

    def receive(self):
        message = b""
        while True:
            first, second = self._read(2)
            opcode, length = first & 0x0F, second & 0x7F
            if length == 126:
                length = struct.unpack(">H", self._read(2))[0]
            elif length == 127:
                length = struct.unpack(">Q", self._read(8))[0]
            mask = self._read(4) if second & 0x80 else None
            payload = self._read(length)
            if mask:
                payload = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
            if opcode == 0x9:
                self._send_frame(0xA, payload)
                continue
            if opcode == 0x8:
                raise RuntimeError("the browser closed the WebSocket")
            message += payload
            if first & 0x80:
                return message.decode()


class DevTools:
    def __init__(self, url):
        self.ws = WebSocket(url)
        self.next_id = 0
        self.events = []

    def call(self, method, **params):
        self.next_id += 1
        ident = self.next_id
        self.ws.send(json.dumps({"id": ident, "method": method, "params": params}))
        while True:
            message = json.loads(self.ws.receive())
            if message.get("id") == ident:
                if "error" in message:
                    raise RuntimeError("%s: %s" % (method, message["error"]))
                return message.get("result", {})
            if "method" in message:
                self.events.append(message)

    def evaluate(self, expression):
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True,
                           awaitPromise=True)
        if "exceptionDetails" in result:
            raise RuntimeError("page script failed: %s" % json.dumps(result["exceptionDetails"])[:600])
        return result["result"].get("value")

    def wait_for(self, expression, seconds=15):
        stop = min(time.monotonic() + seconds, DEADLINE)
        while time.monotonic() < stop:
            value = self.evaluate(expression)
            if value:
                return value
            time.sleep(0.05)
        return None

    def click(self, x, y):
        for kind in ("mouseMoved", "mousePressed", "mouseReleased"):
            self.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left",
                      clickCount=1)

    def problems(self):
        """Console errors, uncaught exceptions and CSP refusals seen so far."""
        found = []
        for event in self.events:
            method, params = event["method"], event.get("params", {})
            if method == "Runtime.exceptionThrown":
                found.append(json.dumps(params)[:300])
            elif method == "Runtime.consoleAPICalled" and params.get("type") == "error":
                found.append(json.dumps(params.get("args"))[:300])
            elif method == "Log.entryAdded" and params["entry"].get("level") == "error":
                found.append(params["entry"].get("text", "")[:300])
        return found


def find_browser():
    named = os.environ.get("DSOND_CHROMIUM")
    if named:
        return named
    for name in ("chromium-headless-shell", "chromium"):
        path = shutil.which(name)
        if path:
            return path
    return None


def start_dsond(work):
    db = os.path.join(work, "db.sqlite")
    for content_path, file in DEMO:
        subprocess.run([DSOND, "ingest", "--db", db, "--as", content_path, os.path.join(ROOT, file)],
                       check=True, stdout=subprocess.DEVNULL)
    log = open(os.path.join(work, "dsond.log"), "w+")
    server = subprocess.Popen([DSOND, "serve", "--listen", "127.0.0.1:0", "--db", db, "--threads", "2"],
                              stdout=log, stderr=subprocess.STDOUT)
    for _ in range(200):
        log.seek(0)
        found = re.search(r'"msg":"listening".*?"port":(\d+)', log.read())
        if found:
            return server, int(found.group(1))
        time.sleep(0.05)
    raise RuntimeError("dsond did not start")


def start_browser(binary, work):
    args = [binary, "--headless", "--disable-gpu", "--no-first-run", "--no-default-browser-check",
            "--remote-debugging-port=0", "--user-data-dir=" + os.path.join(work, "profile"),
            "--window-size=1280,900", "about:blank"]
    if os.geteuid() == 0:
        args.insert(1, "--no-sandbox")
    browser = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    while time.monotonic() < DEADLINE:
        line = browser.stderr.readline()
        if not line:
            break
        found = re.search(r"DevTools listening on (ws://\S+)", line)
        if found:
            return browser, found.group(1)
    raise RuntimeError("the browser did not open its DevTools port")


def page_socket(browser_url):
    port = urllib.parse.urlparse(browser_url).port
    with urllib.request.urlopen("http://127.0.0.1:%d/json/list" % port, timeout=10) as answer:
        targets = json.load(answer)
    return next(t["webSocketDebuggerUrl"] for t in targets if t.get("type") == "page")


def get_json(port, path):
    with urllib.request.urlopen("http://127.0.0.1:%d%s" % (port, path), timeout=10) as answer:
        return json.load(answer)


def solve(matrix, vector):
    """Gaussian elimination with partial pivoting: matrix x = vector."""
    n = len(vector)
    a = [row[:] + [vector[i]] for i, row in enumerate(matrix)]
    for col in range(n):
        pivot = max(range(col, n), key=lambda r: abs(a[r][col]))
        a[col], a[pivot] = a[pivot], a[col]
        if abs(a[col][col]) < 1e-12:
            raise ValueError("singular fit")
        for r in range(n):
            if r != col:
                f = a[r][col] / a[col][col]
                a[r] = [x - f * y for x, y in zip(a[r], a[col])]
    return [a[i][n] / a[i][i] for i in range(n)]


def joints(dev):
    """Every drawn joint: view, URI and the centre of its circle on the screen."""
    return dev.evaluate("""
      Array.from(document.querySelectorAll('circle.joint')).map(c => {
        const r = c.getBoundingClientRect();
        return {view: c.closest('g.view').dataset.view, uri: c.dataset.uri,
                x: r.left + r.width / 2, y: r.top + r.height / 2,
                title: c.querySelector('title') ? c.querySelector('title').textContent : ''};
      })""")


def compare(name, drawn, answer):
    """One scale k and offsets map world (x, y) to the front view and (z, y) to
    the side view: screen x = a + k x, y = b - k y; side x = c + k z, y = d - k y."""
    world = {n["uri"]: n["position"] for n in answer["nodes"]}
    uris = {j["uri"] for j in drawn}
    if uris != set(world) or len(drawn) != 2 * len(world):
        return report(False, name, "drawn joints %d (%d URIs) for %d answered nodes"
                      % (len(drawn), len(uris), len(world)))
    rows, values = [], []
    for j in drawn:
        x, y, z = world[j["uri"]]
        if j["view"] == "front":
            rows += [[x, 1, 0, 0, 0], [-y, 0, 1, 0, 0]]
        else:
            rows += [[z, 0, 0, 1, 0], [-y, 0, 0, 0, 1]]
        values += [j["x"], j["y"]]
    normal = [[sum(r[i] * r[k] for r in rows) for k in range(5)] for i in range(5)]
    rhs = [sum(r[i] * v for r, v in zip(rows, values)) for i in range(5)]
    k, a, b, c, d = solve(normal, rhs)
    worst = max(abs(sum(ri * pi for ri, pi in zip(r, (k, a, b, c, d))) - v)
                for r, v in zip(rows, values))
    return report(k > 0 and worst <= TOLERANCE_PX and abs(b - d) <= TOLERANCE_PX, name,
                  "scale %.4f px/cm, worst joint %.3f px off, vertical offsets %.3f / %.3f"
                  % (k, worst, b, d))


def drawn_count(dev):
    return int(dev.evaluate("document.body.dataset.drawn") or 0)


def wait_drawn_after(dev, before, must_contain=None):
    condition = "Number(document.body.dataset.drawn) > %d" % before
    if must_contain is not None:
        condition += " && document.body.dataset.query.includes(%s)" % json.dumps(must_contain)
    return dev.wait_for(condition)


def run(port, dev):
    dev.call("Runtime.enable")
    dev.call("Log.enable")
    dev.call("Page.enable")
    dev.call("Page.navigate", url="http://127.0.0.1:%d/" % port)
    if not report(dev.wait_for("Number(document.body && document.body.dataset.drawn) >= 1", 20),
                  "page-draws-the-first-figure",
                  "status: %s" % dev.evaluate("document.getElementById('status') && "
                                              "document.getElementById('status').textContent")):
        return
    report(dev.evaluate("document.contentType") == "text/html", "page-is-html")
    options = dev.evaluate("Array.from(document.querySelectorAll('#figure option')).map(o => o.value)")
    report(FIGURE in options and INSTANCE in options, "figure-list-has-definition-and-instance",
           repr(options))
    dev.evaluate("document.getElementById('figure').value") == FIGURE or report(
        False, "first-figure-is-the-definition")
    query = dev.evaluate("document.body.dataset.query")
    rest = get_json(port, "/v1/transforms?" + query)
    before = joints(dev)
    compare("joints-match-transforms-at-rest", before, rest)
    report(all(j["title"] for j in before) and
           any(j["title"].startswith("l_forearm") for j in before), "joints-have-titles")

    # A real click on the forearm's joint selects it; its sliders get its limits.
    elbow = next(j for j in before if j["uri"] == FOREARM and j["view"] == "front")
    dev.click(elbow["x"], elbow["y"])
    report(dev.wait_for("document.getElementById('bone').value === %s && "
                        "document.getElementById('slider-y') !== null" % json.dumps(FOREARM)),
           "clicking-a-joint-selects-its-bone")
    node = get_json(port, "/v1/nodes?uri=" + urllib.parse.quote(FOREARM, safe=""))
    limits = node["channels"]["rotation"]["y"]
    slider = dev.evaluate("""(() => { const s = document.getElementById('slider-y');
        const r = s.getBoundingClientRect();
        return {min: Number(s.min), max: Number(s.max), value: Number(s.value),
                left: r.left, top: r.top, width: r.width, height: r.height}; })()""")
    report(slider["min"] == limits["min"] and slider["max"] == limits["max"],
           "slider-has-the-bone-limits", "slider %r, channel %r" % (slider, limits))

    # Real mouse input on the range input: the page's own handler redraws.
    count = drawn_count(dev)
    dev.click(slider["left"] + slider["width"] * 0.2, slider["top"] + slider["height"] / 2)
    key = FOREARM + "?rotation/y"
    value = dev.evaluate("Number(document.getElementById('slider-y').value)")
    report(value is not None and value != slider["value"], "slider-moves-under-the-mouse",
           "value %r, was %r" % (value, slider["value"]))
    if not report(wait_drawn_after(dev, count, urllib.parse.urlencode({key: str(value)})),
                  "moving-the-slider-redraws", dev.evaluate("document.body.dataset.query")):
        return
    query = dev.evaluate("document.body.dataset.query")
    bent = get_json(port, "/v1/transforms?" + query)
    after = joints(dev)
    compare("joints-match-transforms-after-the-slider", after, bent)
    hand_before = next(j for j in before if j["uri"] == HAND and j["view"] == "front")
    hand_after = next(j for j in after if j["uri"] == HAND and j["view"] == "front")
    moved = abs(hand_after["x"] - hand_before["x"]) + abs(hand_after["y"] - hand_before["y"])
    report(moved > 5, "the-hand-moves-on-screen", "moved %.2f px" % moved)

    # A dial, through the page's dial list and its slider (clicked at the end: its max).
    count = drawn_count(dev)
    dev.evaluate("(() => { const d = document.getElementById('dial'); d.value = %s;"
                 " d.dispatchEvent(new Event('change')); })()" % json.dumps(DIAL))
    dial = dev.wait_for("""(() => { const s = document.getElementById('slider-value');
        if (!s) return null; const r = s.getBoundingClientRect();
        return {left: r.left, top: r.top, width: r.width, height: r.height, max: Number(s.max)}; })()""")
    if report(dial is not None, "dial-list-offers-the-morphs"):
        dev.click(dial["left"] + dial["width"] - 1, dial["top"] + dial["height"] / 2)
        dial_key = DIAL + "?value"
        dial_value = dev.evaluate("Number(document.getElementById('slider-value').value)")
        if report(wait_drawn_after(dev, count, urllib.parse.urlencode({dial_key: str(dial_value)})),
                  "moving-a-dial-redraws", "value %r" % dial_value):
            query = dev.evaluate("document.body.dataset.query")
            compare("joints-match-transforms-with-a-dial", joints(dev),
                    get_json(port, "/v1/transforms?" + query))

    # The scene's instance of the figure, picked in the page's list.
    count = drawn_count(dev)
    dev.evaluate("(() => { const f = document.getElementById('figure'); f.value = %s;"
                 " f.dispatchEvent(new Event('change')); })()" % json.dumps(INSTANCE))
    if report(wait_drawn_after(dev, count, urllib.parse.urlencode({"figure": INSTANCE})),
              "picking-a-scene-instance-redraws"):
        query = dev.evaluate("document.body.dataset.query")
        compare("joints-match-transforms-of-the-instance", joints(dev),
                get_json(port, "/v1/transforms?" + query))

    problems = dev.problems()
    report(not problems, "page-has-no-console-errors", "; ".join(problems))

    # The picture on its own, as a browser shows an SVG document.
    svg_query = urllib.parse.urlencode({"figure": FIGURE, FOREARM + "?rotation/y": "-60"})
    dev.events.clear()
    dev.call("Page.navigate", url="http://127.0.0.1:%d/v1/transforms.svg?%s" % (port, svg_query))
    loaded = dev.wait_for("document.readyState === 'complete' && document.contentType === 'image/svg+xml'"
                          " && document.documentElement.localName === 'svg'")
    if report(loaded, "svg-opens-as-an-svg-document", str(dev.evaluate("document.contentType"))):
        drawn = joints(dev)
        compare("svg-joints-match-transforms", drawn,
                get_json(port, "/v1/transforms?" + svg_query))
        hand = next(j for j in drawn if j["uri"] == HAND and j["view"] == "side")
        dev.call("Input.dispatchMouseEvent", type="mouseMoved", x=hand["x"], y=hand["y"])
        hovered = dev.wait_for("(() => { const c = document.querySelector('circle.joint:hover');"
                               " return c && c.querySelector('title').textContent; })()", 5)
        report(hovered is not None and hovered.startswith("l_hand"), "hovering-a-joint-shows-its-title",
               repr(hovered))
        report(not dev.problems(), "svg-has-no-console-errors", "; ".join(dev.problems()))


def main():
    binary = find_browser()
    if not binary:
        report(False, "browser-installed", "no chromium-headless-shell or chromium: run make deps")
        print("RESULT browser %d %d" % (passed, failed))
        return 1
    work = tempfile.mkdtemp(prefix="dsond-browser-")
    server = browser = None
    try:
        server, port = start_dsond(work)
        browser, url = start_browser(binary, work)
        dev = DevTools(page_socket(url))
        run(port, dev)
    except Exception as error:  # a broken step is a failure, not a crash
        report(False, "run", "%s: %s" % (type(error).__name__, error))
    finally:
        if browser is not None:
            try:
                os.killpg(browser.pid, signal.SIGKILL)
            except OSError:
                pass
            browser.wait()
        if server is not None:
            server.send_signal(signal.SIGTERM)
            try:
                status = server.wait(timeout=15)
            except subprocess.TimeoutExpired:
                server.kill()
                status = -1
            report(status == 0, "dsond-stops-cleanly", "exit status %s" % status)
            with open(os.path.join(work, "dsond.log")) as log:
                text = log.read()
            report("AddressSanitizer" not in text and "runtime error" not in text,
                   "dsond-has-no-sanitizer-report")
        shutil.rmtree(work, ignore_errors=True)
    print("RESULT browser %d %d" % (passed, failed))
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
