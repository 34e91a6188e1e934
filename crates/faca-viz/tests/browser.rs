//! The HTML viewer in a real headless Chromium, driven over the Chrome
//! DevTools Protocol on `--remote-debugging-pipe` (fds 3 and 4; no
//! websocket needed). Needs Debian's `chromium` (`apt-get install -y
//! chromium`); fails, never skips, without it. `FACA_CHROMIUM` overrides
//! the binary's path.

mod common;

use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use faca_planners::PlannerKind;
use serde_json::{Value, json};

struct Browser {
    child: Child,
    stdin: ChildStdin,
    rx: Receiver<Value>,
    next_id: u64,
    session: Option<String>,
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Browser {
    fn launch(profile: &std::path::Path) -> Browser {
        let bin = std::env::var("FACA_CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
        assert!(
            std::path::Path::new(&bin).exists(),
            "headless Chromium not found at {bin}: install it with `apt-get install -y chromium` \
             (or set FACA_CHROMIUM to its path); this test needs a real browser"
        );
        let log = std::fs::File::create(profile.with_extension("log")).unwrap();
        // The shell maps our pipes onto fds 3 (commands in) and 4 (replies
        // out), which is what --remote-debugging-pipe talks on.
        let script = format!(
            "exec '{bin}' --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
             --disable-background-networking --disable-component-update --disable-sync \
             --disable-extensions --mute-audio --remote-debugging-pipe --user-data-dir='{}' \
             about:blank 3<&0 4>&1 0</dev/null 1>/dev/null",
            profile.display()
        );
        let mut child = Command::new("sh")
            .arg("-c")
            .arg(script)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::from(log))
            .spawn()
            .expect("cannot start sh");
        let stdin = child.stdin.take().unwrap();
        let stdout = child.stdout.take().unwrap();
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            let mut r = BufReader::new(stdout);
            loop {
                let mut buf = Vec::new();
                match r.read_until(0, &mut buf) {
                    Ok(0) | Err(_) => break,
                    Ok(_) => {
                        buf.pop();
                        if let Ok(v) = serde_json::from_slice::<Value>(&buf)
                            && tx.send(v).is_err()
                        {
                            break;
                        }
                    }
                }
            }
        });
        Browser {
            child,
            stdin,
            rx,
            next_id: 1,
            session: None,
        }
    }

    fn call(&mut self, method: &str, params: Value) -> Value {
        let id = self.next_id;
        self.next_id += 1;
        let mut msg = json!({ "id": id, "method": method, "params": params });
        if let Some(s) = &self.session {
            msg["sessionId"] = json!(s);
        }
        let mut bytes = serde_json::to_vec(&msg).unwrap();
        bytes.push(0);
        self.stdin.write_all(&bytes).unwrap();
        self.stdin.flush().unwrap();
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let v = self
                .rx
                .recv_timeout(left)
                .unwrap_or_else(|_| panic!("no reply from Chromium to {method}"));
            if v["id"] == json!(id) {
                assert!(v.get("error").is_none(), "{method} failed: {v}");
                return v["result"].clone();
            }
        }
    }

    fn eval(&mut self, expr: &str) -> Value {
        let r = self.call(
            "Runtime.evaluate",
            json!({ "expression": expr, "returnByValue": true, "awaitPromise": true }),
        );
        assert!(r.get("exceptionDetails").is_none(), "`{expr}` threw: {r}");
        r["result"]["value"].clone()
    }

    fn click(&mut self, x: f64, y: f64) {
        for kind in ["mousePressed", "mouseReleased"] {
            self.call(
                "Input.dispatchMouseEvent",
                json!({ "type": kind, "x": x, "y": y, "button": "left", "clickCount": 1 }),
            );
        }
    }

    /// Centre of an element's box, in page pixels.
    fn centre_of(&mut self, sel: &str) -> (f64, f64) {
        let r = self.eval(&format!(
            "(() => {{ const r = document.querySelector('{sel}').getBoundingClientRect(); \
             return [r.left + r.width / 2, r.top + r.height / 2, r.left, r.width]; }})()"
        ));
        (r[0].as_f64().unwrap(), r[1].as_f64().unwrap())
    }

    fn wait_for(&mut self, expr: &str, secs: u64) -> bool {
        let deadline = Instant::now() + Duration::from_secs(secs);
        while Instant::now() < deadline {
            if self.eval(expr) == json!(true) {
                return true;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        false
    }
}

fn base64_decode(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("bad base64"),
    };
    let bytes: Vec<u8> = s
        .bytes()
        .filter(|&c| c != b'=' && !c.is_ascii_whitespace())
        .collect();
    let mut out = Vec::with_capacity(bytes.len() * 3 / 4);
    for ch in bytes.chunks(4) {
        let v: Vec<u32> = ch.iter().map(|&c| val(c) as u32).collect();
        let n = v
            .iter()
            .enumerate()
            .fold(0u32, |acc, (i, x)| acc | (x << (18 - 6 * i)));
        out.push((n >> 16) as u8);
        if v.len() > 2 {
            out.push((n >> 8) as u8);
        }
        if v.len() > 3 {
            out.push(n as u8);
        }
    }
    out
}

#[test]
fn viewer_plays_seeks_and_shows_an_agent_in_headless_chromium() {
    let (run, traj) = common::run(PlannerKind::Faca, 2);
    let dir = common::out_dir();
    let page = dir.join("viewer.html");
    faca_viz::html(&run, &traj, &page).unwrap();
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "the page must need no network"
    );
    assert!(!html.contains("<script src"), "scripts are inline");

    let profile = dir.join("chromium-profile");
    let _ = std::fs::remove_dir_all(&profile);
    std::fs::create_dir_all(&profile).unwrap();
    let mut b = Browser::launch(&profile);
    let url = format!("file://{}", page.canonicalize().unwrap().display());
    let target = b.call("Target.createTarget", json!({ "url": "about:blank" }));
    let attached = b.call(
        "Target.attachToTarget",
        json!({ "targetId": target["targetId"], "flatten": true }),
    );
    b.session = Some(attached["sessionId"].as_str().unwrap().to_string());
    b.call(
        "Emulation.setDeviceMetricsOverride",
        json!({ "width": 1240, "height": 760, "deviceScaleFactor": 1, "mobile": false }),
    );
    b.call("Page.enable", json!({}));
    b.call("Page.navigate", json!({ "url": url }));
    assert!(
        b.wait_for("typeof window.facaViewer === 'object'", 20),
        "the viewer did not load"
    );

    let frames = b.eval("facaViewer.frames()").as_u64().unwrap() as usize;
    assert_eq!(frames, traj.len());
    assert_eq!(b.eval("facaViewer.frame()"), json!(0));
    assert_eq!(
        b.eval("document.getElementById('time').textContent"),
        json!("t = 0.00 s")
    );

    // The agents are drawn where the trajectory says, in their colours.
    let check_drawn = |b: &mut Browser, frame: usize| {
        let drawn = b.eval("facaViewer.drawnPositions()");
        let drawn = drawn.as_array().unwrap();
        assert_eq!(drawn.len(), traj.ids.len());
        let mut coloured = 0;
        for (k, d) in drawn.iter().enumerate() {
            assert_eq!(d["id"], json!(traj.ids[k]));
            let p = traj.positions[frame][k];
            let e = b.eval(&format!("facaViewer.worldToCanvas({}, {})", p[0], p[1]));
            let (x, y) = (d["x"].as_f64().unwrap(), d["y"].as_f64().unwrap());
            assert!(
                (e[0].as_f64().unwrap() - x).abs() < 0.5
                    && (e[1].as_f64().unwrap() - y).abs() < 0.5
            );
            let px = b.eval(&format!(
                "Array.from(document.getElementById('canvas').getContext('2d').getImageData({}, {}, 1, 1).data)",
                (x + 4.5).round(),
                y.round()
            ));
            let want = b.eval(&format!("facaViewer.data.agents[{k}].color"));
            let want = want.as_str().unwrap();
            let hex = format!(
                "#{:02x}{:02x}{:02x}",
                px[0].as_u64().unwrap(),
                px[1].as_u64().unwrap(),
                px[2].as_u64().unwrap()
            );
            if hex == want {
                coloured += 1;
            }
        }
        // Discs can overlap near the gap; most must show their own colour.
        assert!(
            coloured * 4 >= traj.ids.len() * 3,
            "only {coloured} agents drawn in their colour"
        );
    };
    check_drawn(&mut b, 0);

    // Play: time advances.
    let (px, py) = b.centre_of("#play");
    b.click(px, py);
    assert!(
        b.wait_for("facaViewer.playing() && facaViewer.frame() > 5", 10),
        "play did not advance"
    );
    let (qx, qy) = b.centre_of("#pause");
    b.click(qx, qy);
    assert_eq!(b.eval("facaViewer.playing()"), json!(false));
    let f1 = b.eval("facaViewer.frame()").as_u64().unwrap();
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(
        b.eval("facaViewer.frame()").as_u64().unwrap(),
        f1,
        "pause stops the replay"
    );

    // The slider: click at 60% of its track.
    let r = b.eval(
        "(() => { const r = document.getElementById('slider').getBoundingClientRect(); return [r.left, r.top, r.width, r.height]; })()",
    );
    let (l, t, w, h) = (
        r[0].as_f64().unwrap(),
        r[1].as_f64().unwrap(),
        r[2].as_f64().unwrap(),
        r[3].as_f64().unwrap(),
    );
    b.click(l + 0.6 * w, t + h / 2.0);
    let f = b.eval("facaViewer.frame()").as_u64().unwrap() as usize;
    let target = 0.6 * (frames - 1) as f64;
    assert!(
        (f as f64 - target).abs() < 0.06 * frames as f64,
        "slider moved to frame {f}, expected about {target}"
    );
    let shown = b.eval("document.getElementById('time').textContent");
    assert_eq!(shown, json!(format!("t = {:.2} s", traj.times[f])));
    check_drawn(&mut b, f);

    // Click an agent: its details appear.
    let drawn = b.eval("facaViewer.drawnPositions()");
    let k = 0;
    let (ax, ay) = (
        drawn[k]["x"].as_f64().unwrap(),
        drawn[k]["y"].as_f64().unwrap(),
    );
    let c = b.eval("(() => { const r = document.getElementById('canvas').getBoundingClientRect(); return [r.left, r.top]; })()");
    let (cx, cy) = (c[0].as_f64().unwrap(), c[1].as_f64().unwrap());
    let expect_id = b.eval(&format!("facaViewer.agentAt({ax}, {ay})"));
    b.click(cx + ax, cy + ay);
    assert_eq!(b.eval("facaViewer.selected()"), expect_id);
    let id = expect_id.as_u64().unwrap() as u32;
    let agent = run.agents.iter().find(|a| a.id == id).unwrap();
    let info = b.eval("document.getElementById('info').innerText");
    let info = info.as_str().unwrap();
    assert!(info.contains(&agent.role), "{info}");
    assert!(info.contains(&agent.mission), "{info}");
    let n_dlg = run
        .dialogues
        .iter()
        .filter(|d| d.robots.contains(&id))
        .count();
    assert!(info.contains(&format!("{n_dlg} dialogue")), "{info}");
    assert_eq!(
        b.eval("!!document.getElementById('prio')"),
        json!(true),
        "priority chart"
    );

    let shot = b.call("Page.captureScreenshot", json!({ "format": "png" }));
    let png = base64_decode(shot["data"].as_str().unwrap());
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let out = dir.join("viewer-screenshot.png");
    std::fs::write(&out, &png).unwrap();
    println!("screenshot: {}", out.display());
    b.session = None;
    let _ = b.call("Browser.close", json!({}));
}
