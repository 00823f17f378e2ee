//! The page in headless Chromium (fantoccini + chromedriver) against a real station and a real
//! Zenoh peer playing the robot: loading with and without the token, the colour bar's green
//! side, keyboard and gamepad commands in tank and FLC, SIGNAL LOST, the video rate and the DoA
//! latency.
//!
//! One Chromium at a time (the tests take a lock); skipped with one line when chromium or
//! chromedriver is not installed. Screenshots go to `target/station-screenshots/`.

#![allow(clippy::unwrap_used)]

mod common;

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

use common::*;
use fantoccini::actions::{InputSource, KeyAction, KeyActions};
use fantoccini::{Client, ClientBuilder, Locator};
use serde_json::{Value, json};

/// One browser at a time on a small machine.
static ONE_BROWSER: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

fn tool(env: &str, default: &str) -> Option<PathBuf> {
    let p = std::env::var_os(env).map_or_else(|| PathBuf::from(default), PathBuf::from);
    p.exists().then_some(p)
}

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target"),
        PathBuf::from,
    )
}

struct Browser {
    client: Client,
    driver: Child,
    profile: PathBuf,
}

impl Browser {
    /// Chromium under chromedriver, or None (with the line saying so) when either is missing.
    async fn start(test: &str) -> Option<Browser> {
        let (Some(chromium), Some(driver)) = (
            tool("CHROMIUM", "/usr/bin/chromium"),
            tool("CHROMEDRIVER", "/usr/bin/chromedriver"),
        ) else {
            println!("{test}: skipped: chromium or chromedriver is not installed");
            return None;
        };
        let port = free_port();
        let driver = Command::new(driver)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let profile = std::env::temp_dir().join(format!(
            "station-chromium-{}-{}",
            std::process::id(),
            unix_ns()
        ));
        std::fs::create_dir_all(&profile).unwrap();
        let args = [
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--window-size=1280,900",
            &format!("--user-data-dir={}", profile.display()),
        ];
        let mut caps = serde_json::Map::new();
        caps.insert(
            "goog:chromeOptions".into(),
            json!({"binary": chromium, "args": args}),
        );
        let url = format!("http://127.0.0.1:{port}");
        let end = Instant::now() + Duration::from_secs(20);
        let client = loop {
            let connector = hyper_util::client::legacy::connect::HttpConnector::new();
            match ClientBuilder::new(connector)
                .capabilities(caps.clone())
                .connect(&url)
                .await
            {
                Ok(c) => break c,
                Err(e) if Instant::now() < end => {
                    let _ = e;
                    tokio::time::sleep(Duration::from_millis(100)).await;
                }
                Err(e) => panic!("chromedriver on {url}: {e}"),
            }
        };
        Some(Browser {
            client,
            driver,
            profile,
        })
    }

    async fn screenshot(&self, name: &str) {
        let dir = target_dir().join("station-screenshots");
        std::fs::create_dir_all(&dir).unwrap();
        let png = self.client.screenshot().await.unwrap();
        assert_eq!(&png[1..4], b"PNG");
        std::fs::write(dir.join(format!("{name}.png")), png).unwrap();
    }

    async fn js(&self, script: &str) -> Value {
        self.client.execute(script, vec![]).await.unwrap()
    }

    async fn attr(&self, id: &str, name: &str) -> Option<String> {
        let el = self.client.find(Locator::Id(id)).await.unwrap();
        el.attr(name).await.unwrap()
    }

    async fn signal_lost_shown(&self) -> bool {
        let el = self.client.find(Locator::Id("signal-lost")).await.unwrap();
        el.is_displayed().await.unwrap()
    }

    /// Waits (polling the page) until `f` of the script's value holds.
    async fn until(&self, timeout: Duration, script: &str, f: impl Fn(&Value) -> bool) -> Value {
        let end = Instant::now() + timeout;
        loop {
            let v = self.js(script).await;
            if f(&v) || Instant::now() > end {
                return v;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    /// Opens the station's page with `robot` sending its radio samples every 50 ms (the
    /// heartbeat, returned) and waits until the page shows the link up.
    async fn open_linked(
        &self,
        station: &station::Station,
        robot: &Arc<Robot>,
    ) -> tokio::task::JoinHandle<()> {
        self.client.goto(&station.url()).await.unwrap();
        let beat = heartbeat(robot.clone(), Duration::from_millis(50));
        self.until(
            Duration::from_secs(5),
            "return window.station.state.link",
            |v| v == &json!(true),
        )
        .await;
        beat
    }

    async fn close(mut self) {
        let _ = self.client.close().await;
        let _ = self.driver.kill();
        let _ = self.driver.wait();
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

fn rgb(v: &Value) -> [i64; 3] {
    let s = v.as_str().unwrap_or("0,0,0");
    let p: Vec<i64> = s
        .split(',')
        .map(|x| x.trim().parse().unwrap_or(-1))
        .collect();
    [p[0], p[1], p[2]]
}

const EDGES: &str = "return ['top','right','bottom','left'].map(e => document.getElementById('bar-' + e).dataset.rgb || '')";

fn edges(v: &Value) -> Vec<[i64; 3]> {
    v.as_array().unwrap().iter().map(rgb).collect()
}

fn green(c: [i64; 3]) -> bool {
    c[1] > 200 && c[0] < 60
}
fn red(c: [i64; 3]) -> bool {
    c[0] > 200 && c[1] < 60
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_loads_with_the_token_and_is_refused_without() {
    let _one = ONE_BROWSER.lock().await;
    let Some(b) = Browser::start("the_page_loads_with_the_token_and_is_refused_without").await
    else {
        return;
    };
    let robot = Arc::new(Robot::start("ugv1").await);
    let station = robot.station(|_| {}).await;
    b.client
        .goto(&format!("http://{}/", station.local_addr()))
        .await
        .unwrap();
    let source = b.client.source().await.unwrap();
    assert!(
        source.contains("401") && !source.contains("colour-bar"),
        "{source}"
    );
    b.screenshot("refused_without_token").await;
    assert!(b.client.find(Locator::Id("mode")).await.is_err());

    b.client.goto(&station.url()).await.unwrap();
    assert_eq!(b.attr("mode", "data-mode").await.as_deref(), Some("tank"));
    assert!(b.signal_lost_shown().await, "lost until the robot is heard");
    let beat = heartbeat(robot.clone(), Duration::from_millis(100));
    robot.publish("doa", &doa(1, [-60.0; 4])).await;
    let up = b
        .until(
            Duration::from_secs(5),
            "return window.station.state.link",
            |v| v == &json!(true),
        )
        .await;
    assert_eq!(up, json!(true));
    assert!(!b.signal_lost_shown().await);
    b.screenshot("loaded").await;
    let stats = station.stats();
    assert_eq!(stats.refused_token, 1);
    assert_eq!(stats.pages, 1);
    beat.abort();
    b.close().await;
    station.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_colour_bar_is_green_on_the_aps_side_and_follows_the_pan() {
    let _one = ONE_BROWSER.lock().await;
    let Some(b) =
        Browser::start("the_colour_bar_is_green_on_the_aps_side_and_follows_the_pan").await
    else {
        return;
    };
    let robot = Arc::new(Robot::start("ugv1").await);
    let station = robot.station(|_| {}).await;
    b.client.goto(&station.url()).await.unwrap();
    let mut seq = 0;
    let mut frame = 0;
    // AP on the robot's left: FL and BL high (FR, FL, BR, BL).
    let left = [-80.0, -40.0, -80.0, -40.0];
    let right = [-40.0, -80.0, -40.0, -80.0];
    let mut show = async |corners: [f32; 4], pan: f64, n: usize| {
        for _ in 0..n {
            seq += 1;
            frame += 1;
            robot
                .publish_camera(&camera_header(frame, pan), &jpeg(frame))
                .await;
            robot.publish("doa", &doa(seq, corners)).await;
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        seq
    };
    let last = show(left, 0.0, 10).await;
    let v = b
        .until(
            Duration::from_secs(5),
            "return window.station.state.doa && window.station.state.doa.seq",
            |v| v.as_u64() == Some(last),
        )
        .await;
    assert_eq!(
        v.as_u64(),
        Some(last),
        "the page never drew the newest report"
    );
    let e = edges(&b.js(EDGES).await);
    b.screenshot("colour_bar_ap_left").await;
    // top, right, bottom, left: green on the left, red on the right, half-way ahead and behind.
    assert!(green(e[3]) && red(e[1]), "{e:?}");
    for mid in [e[0], e[2]] {
        assert!(
            (100..=155).contains(&mid[0]) && (100..=155).contains(&mid[1]),
            "{e:?}"
        );
    }
    // The JS model agrees with the pixels.
    let model = b
        .js("return [0, -90, 180, 90].map(d => window.station.colourAt(d).join(','))")
        .await;
    assert_eq!(edges(&model), e);

    let last = show(right, 0.0, 5).await;
    b.until(
        Duration::from_secs(5),
        "return window.station.state.doa.seq",
        |v| v.as_u64() == Some(last),
    )
    .await;
    let e = b
        .until(Duration::from_secs(2), EDGES, |v| green(edges(v)[1]))
        .await;
    let e = edges(&e);
    b.screenshot("colour_bar_ap_right").await;
    assert!(green(e[1]) && red(e[3]), "{e:?}");

    // The camera looks left (pan +90°): the AP on the robot's left is ahead in the view.
    let last = show(left, std::f64::consts::FRAC_PI_2, 5).await;
    b.until(
        Duration::from_secs(5),
        "return window.station.state.doa.seq",
        |v| v.as_u64() == Some(last),
    )
    .await;
    let e = b
        .until(Duration::from_secs(2), EDGES, |v| green(edges(v)[0]))
        .await;
    let e = edges(&e);
    b.screenshot("colour_bar_ap_left_camera_left").await;
    assert!(green(e[0]) && red(e[2]), "{e:?}");

    // The RSS of the link adapter: -60 dBm is 2 × (-60 + 100) = 80 %, four bars of five.
    let pct = b
        .client
        .find(Locator::Id("rss-pct"))
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert_eq!(pct, "80%");
    assert_eq!(b.attr("rss-bars", "data-bars").await.as_deref(), Some("4"));

    // Latency from the bridge's stamp to the redraw, at 10 Hz for 5 s.
    let before = station.stats().doa_latency_ms.count;
    for _ in 0..50 {
        seq += 1;
        robot
            .publish("doa", &doa(seq, if seq % 2 == 0 { left } else { right }))
            .await;
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    tokio::time::sleep(Duration::from_millis(300)).await;
    let l = station.stats().doa_latency_ms;
    println!(
        "DoA colour bar latency (bridge_rx -> rendered): p50 {:.2} ms, p99 {:.2} ms, {} redraws",
        l.p50, l.p99, l.count
    );
    assert!(l.count >= before + 45, "{l:?}");
    assert!(l.p50 > 0.0 && l.p99 < 200.0, "{l:?}");
    b.close().await;
    station.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn keys_drive_in_tank_and_m_switches_to_free_look() {
    let _one = ONE_BROWSER.lock().await;
    let Some(b) = Browser::start("keys_drive_in_tank_and_m_switches_to_free_look").await else {
        return;
    };
    let robot = Arc::new(Robot::start("ugv1").await);
    let station = robot.station(|_| {}).await;
    let beat = b.open_linked(&station, &robot).await;

    // W and D held for 2 s: forward, turning right (clockwise, negative), in tank.
    let hold = |keys: &[char], ms: u64| {
        let mut a = KeyActions::new("keyboard".into());
        for &k in keys {
            a = a.then(KeyAction::Down { value: k });
        }
        a = a.pause(Duration::from_millis(ms));
        for &k in keys {
            a = a.then(KeyAction::Up { value: k });
        }
        a
    };
    b.client
        .perform_actions(hold(&['w', 'd'], 2000))
        .await
        .unwrap();
    assert!(
        eventually(Duration::from_secs(2), || robot
            .commands()
            .last()
            .is_some_and(|(_, c)| c.forward == 0.0 && c.turn == 0.0))
        .await
    );
    let got = robot.commands();
    let driving: Vec<_> = got.iter().filter(|(_, c)| c.forward != 0.0).collect();
    assert!(driving.len() >= 30, "{} commands in 2 s", driving.len());
    // The first command leaves on W's key-down, before D's.
    assert_eq!((driving[0].1.forward, driving[0].1.mode), (1.0, 0));
    for (_, c) in &driving[1..] {
        assert_eq!(
            (c.mode, c.forward, c.turn, c.pan),
            (0, 1.0, -1.0, 0.0),
            "{c:?}"
        );
    }
    let (t0, t1) = (driving[0].0, driving.last().unwrap().0);
    let rate = (driving.len() - 1) as f64 / t1.duration_since(t0).as_secs_f64();
    let s = station.stats();
    println!(
        "keyboard: {} commands at the robot, {rate:.1} per s accepted; station: accepted {}, dropped (rate) {}",
        got.len(),
        s.commands_accepted,
        s.commands_dropped_rate
    );
    assert!((15.0..=21.0).contains(&rate), "{rate}");
    assert_eq!(
        s.commands_dropped_rate, 0,
        "the page keeps to the station's rate"
    );

    // M: free look; D now pans the camera right, the base does not turn.
    b.client.perform_actions(hold(&['m'], 50)).await.unwrap();
    assert_eq!(b.attr("mode", "data-mode").await.as_deref(), Some("flc"));
    b.screenshot("mode_flc").await;
    robot.clear_commands();
    b.client.perform_actions(hold(&['d'], 500)).await.unwrap();
    assert_burst(&robot, |c| c.pan != 0.0, 5, (1, 0.0, 0.0, -1.0)).await;
    // A tap shorter than a command period still gives one command.
    robot.clear_commands();
    b.client.perform_actions(hold(&['s'], 0)).await.unwrap();
    assert!(
        eventually(Duration::from_secs(2), || robot
            .commands()
            .iter()
            .any(|(_, c)| c.forward == -1.0))
        .await
    );
    beat.abort();
    b.close().await;
    station.stop().await;
}

/// After an input is released: waits until the robot's newest command is no longer `moving`, then
/// checks that at least `min` commands were, each exactly `expect` (mode, forward, turn, pan).
async fn assert_burst(
    robot: &Robot,
    moving: impl Fn(&ipc::teleop_messages::OperatorCommand) -> bool,
    min: usize,
    expect: (u32, f64, f64, f64),
) {
    assert!(
        eventually(Duration::from_secs(2), || robot
            .commands()
            .last()
            .is_some_and(|(_, c)| !moving(c)))
        .await,
        "the commands did not come to rest: {:?}",
        robot.commands()
    );
    let got = robot.commands();
    let burst: Vec<_> = got.iter().filter(|(_, c)| moving(c)).collect();
    assert!(burst.len() >= min, "{got:?}");
    for (_, c) in burst {
        assert_eq!((c.mode, c.forward, c.turn, c.pan), expect, "{c:?}");
    }
}

/// A gamepad as the Gamepad API shows one: the page polls `navigator.getGamepads()` every
/// animation frame, so the test replaces it with one pad whose axes and buttons it sets.
/// Headless Chromium has no HID devices; everything after `getGamepads` is the page's own path.
const FAKE_PAD: &str = r#"
    window.__pad = { id: "test pad", connected: true, mapping: "standard",
                     axes: [0, 0, 0, 0], buttons: [{ pressed: false, value: 0 }] };
    Object.defineProperty(navigator, "getGamepads", { value: () => [window.__pad], configurable: true });
    return true;
"#;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_gamepad_drives_pans_and_switches_the_mode() {
    let _one = ONE_BROWSER.lock().await;
    let Some(b) = Browser::start("the_gamepad_drives_pans_and_switches_the_mode").await else {
        return;
    };
    let robot = Arc::new(Robot::start("ugv6").await);
    let station = robot.station(|_| {}).await;
    let beat = b.open_linked(&station, &robot).await;
    b.js(FAKE_PAD).await;
    let axes = |a: [f64; 4]| format!("window.__pad.axes = {a:?}; return true;");
    let settle = || tokio::time::sleep(Duration::from_millis(500));

    // Inside the dead zone (0.15): nothing is sent.
    robot.clear_commands();
    b.js(&axes([0.1, -0.1, 0.1, 0.0])).await;
    settle().await;
    assert!(robot.commands().is_empty(), "{:?}", robot.commands());

    // Left stick up and left, in tank: forward and turning left (up is negative on the pad).
    b.js(&axes([-0.5, -0.8, 0.0, 0.0])).await;
    settle().await;
    b.js(&axes([0.0; 4])).await;
    assert_burst(&robot, |c| c.forward != 0.0, 5, (0, 0.8, 0.5, 0.0)).await;

    // Button A: free look. The right stick to the right pans the view right; the base is not
    // turned by the command (it follows the camera on the robot).
    b.js("window.__pad.buttons[0] = { pressed: true, value: 1 }; return true;")
        .await;
    b.until(
        Duration::from_secs(2),
        "return window.station.state.mode",
        |v| v == &json!("flc"),
    )
    .await;
    b.js("window.__pad.buttons[0] = { pressed: false, value: 0 }; return true;")
        .await;
    settle().await;
    assert_eq!(
        b.attr("mode", "data-mode").await.as_deref(),
        Some("flc"),
        "one press is one switch"
    );
    robot.clear_commands();
    b.js(&axes([0.0, 0.0, 0.6, 0.0])).await;
    settle().await;
    b.js(&axes([0.0; 4])).await;
    assert_burst(&robot, |c| c.pan != 0.0, 5, (1, 0.0, 0.0, -0.6)).await;
    b.screenshot("gamepad_flc").await;
    beat.abort();
    b.close().await;
    station.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn signal_lost_appears_when_the_robot_falls_silent() {
    let _one = ONE_BROWSER.lock().await;
    let Some(b) = Browser::start("signal_lost_appears_when_the_robot_falls_silent").await else {
        return;
    };
    let robot = Arc::new(Robot::start("ugv1").await);
    let station = robot
        .station(|c| c.signal_timeout = Duration::from_millis(500))
        .await;
    b.client.goto(&station.url()).await.unwrap();
    let beat = heartbeat(robot.clone(), Duration::from_millis(50));
    for i in 0..20u64 {
        robot
            .publish(
                "robot_state",
                &robot_state(i, i as f64 * 0.2, (i as f64 * 0.3).sin()),
            )
            .await;
        robot.publish_camera(&camera_header(i, 0.0), &jpeg(i)).await;
    }
    b.until(
        Duration::from_secs(5),
        "return window.station.state.link",
        |v| v == &json!(true),
    )
    .await;
    assert!(!b.signal_lost_shown().await);
    b.screenshot("link_up").await;
    beat.abort();
    let silent = Instant::now();
    let shown = loop {
        if b.signal_lost_shown().await {
            break true;
        }
        if silent.elapsed() > Duration::from_secs(3) {
            break false;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    let after = silent.elapsed();
    assert!(shown, "SIGNAL LOST never appeared");
    assert!(
        after >= Duration::from_millis(400),
        "{after:?}: before the timeout"
    );
    println!(
        "SIGNAL LOST shown {} ms after the robot's last sample",
        after.as_millis()
    );
    b.screenshot("signal_lost").await;
    b.close().await;
    station.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_receives_the_video_at_the_publishing_rate() {
    let _one = ONE_BROWSER.lock().await;
    let Some(b) = Browser::start("the_page_receives_the_video_at_the_publishing_rate").await else {
        return;
    };
    let robot = Arc::new(Robot::start("ugv1").await);
    let station = robot.station(|_| {}).await;
    b.client.goto(&station.url()).await.unwrap();
    // Until the station is connected to the robot.
    let mut i = 0;
    while !station.stats().link_up {
        i += 1;
        robot.publish_camera(&camera_header(i, 0.0), &jpeg(i)).await;
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let frames = robot.clone();
    let publisher = tokio::spawn(async move {
        // 15 Hz on a fixed schedule, not sleep-after-send.
        let mut tick = tokio::time::interval(Duration::from_nanos(1_000_000_000 / 15));
        for k in 0..15 * 6 {
            tick.tick().await;
            frames
                .publish_camera(&camera_header(1000 + k, 0.0), &jpeg(k))
                .await;
        }
    });
    tokio::time::sleep(Duration::from_secs(3)).await;
    let start = b
        .js("return window.station.state.framesReceived")
        .await
        .as_u64()
        .unwrap();
    let t = Instant::now();
    tokio::time::sleep(Duration::from_secs(2)).await;
    let end = b
        .js("return window.station.state.framesReceived")
        .await
        .as_u64()
        .unwrap();
    let page_fps = (end - start) as f64 / t.elapsed().as_secs_f64();
    let window_fps = b
        .js("return window.station.videoFps()")
        .await
        .as_f64()
        .unwrap();
    let station_fps = station.stats().video_fps;
    b.screenshot("video").await;
    publisher.await.unwrap();
    println!(
        "video at 15 Hz: the page received {page_fps:.1} fps over 2 s ({window_fps:.1} over its 5 s window); the station relayed {station_fps:.1} fps"
    );
    assert!((13.0..=17.0).contains(&page_fps), "{page_fps}");
    assert!((13.0..=17.0).contains(&window_fps), "{window_fps}");
    let loaded = b
        .js("return document.getElementById('video').naturalWidth")
        .await;
    assert_eq!(loaded, json!(160), "the JPEG decoded in the page");
    b.close().await;
    station.stop().await;
}

/// The whole chain with the simulated robot: `onboard sim` of a teleop mission (the controller,
/// the simulated world and radio, the camera) with its Zenoh bridge as a child, this station,
/// and the page. The AP stands behind the robot in a corridor: the colour bar is greener behind
/// than ahead; W drives the robot away (its pose on the page moves); the link drops a few
/// metres on, the bridge stops passing traffic, SIGNAL LOST appears and the mission ends by it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_simulated_robot_drives_away_from_its_ap_until_signal_lost() {
    use std::io::BufRead;
    let _one = ONE_BROWSER.lock().await;
    let Some(b) =
        Browser::start("the_simulated_robot_drives_away_from_its_ap_until_signal_lost").await
    else {
        return;
    };
    let mut mission = Command::new(mission_tests::onboard())
        .args(["sim", "tests/missions/teleop_corridor.toml", "--json"])
        .current_dir(mission_tests::root())
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The mission says it runs once its bridge is up.
    let (tx, rx) = std::sync::mpsc::channel();
    let stderr = mission.stderr.take().unwrap();
    let log = std::thread::spawn(move || {
        let mut lines = Vec::new();
        for line in std::io::BufReader::new(stderr).lines() {
            let Ok(line) = line else { break };
            if line.starts_with("teleop: ") {
                let _ = tx.send(());
            }
            lines.push(line);
        }
        lines
    });
    rx.recv_timeout(Duration::from_secs(60))
        .expect("the teleop mission started");
    let mut config = station::StationConfig::new("tcp/127.0.0.1:7447");
    config.listen = "127.0.0.1:0".parse().unwrap();
    let station = station::Station::start(config).await.unwrap();
    b.client.goto(&station.url()).await.unwrap();
    b.until(
        Duration::from_secs(10),
        "return window.station.state.link && window.station.state.doa !== null && window.station.state.pose !== null",
        |v| v == &json!(true),
    )
    .await;
    assert!(!b.signal_lost_shown().await, "the link is up at the start");
    b.screenshot("sim_start").await;
    let x0 = b
        .js("return window.station.state.pose.x")
        .await
        .as_f64()
        .unwrap();
    let hold_w = || {
        KeyActions::new("keyboard".into())
            .then(KeyAction::Down { value: 'w' })
            .pause(Duration::from_millis(700))
            .then(KeyAction::Up { value: 'w' })
    };
    // green minus red of an edge: higher where the signal is stronger.
    let lead = |c: [i64; 3]| c[1] - c[0];
    let (mut behind_greener, mut compared, mut lost) = (0, 0, false);
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(40) {
        if b.signal_lost_shown().await {
            lost = true;
            break;
        }
        let e = edges(&b.js(EDGES).await);
        if e.len() == 4 && e.iter().all(|c| c != &[0, 0, 0]) {
            compared += 1;
            behind_greener += i32::from(lead(e[2]) > lead(e[0]));
        }
        b.client.perform_actions(hold_w()).await.unwrap();
    }
    b.screenshot("sim_signal_lost").await;
    let x1 = b
        .js("return window.station.state.pose.x")
        .await
        .as_f64()
        .unwrap();
    let stats = station.stop().await;
    let out = mission.wait_with_output().unwrap();
    let lines = log.join().unwrap();
    let report: Value = serde_json::from_str(
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .last()
            .unwrap_or("{}"),
    )
    .unwrap();
    println!(
        "end to end: moved {:.2} m on the page; behind greener in {behind_greener} of {compared} \
         looks; station {stats:?}; mission {report}",
        x1 - x0
    );
    assert!(lost, "SIGNAL LOST never appeared; mission log: {lines:?}");
    assert!(x1 - x0 > 1.0, "the robot moved {:.2} m", x1 - x0);
    assert!(
        compared >= 3 && behind_greener * 4 >= compared * 3,
        "the bar was greener behind in {behind_greener} of {compared} looks"
    );
    assert_eq!(out.status.code(), Some(0), "{lines:?}");
    assert_eq!(report["ended_by"], "signal lost", "{report}");
    assert_eq!(report["alloc_per_cycle_max"], 0, "{report}");
    assert!(
        report["operator_commands"].as_u64().unwrap() >= 20,
        "{report}"
    );
    assert!(report["path_length_m"].as_f64().unwrap() > 1.0, "{report}");
    assert!(report["camera_frames"].as_u64().unwrap() > 15, "{report}");
    assert!(stats.commands_accepted >= 20, "{stats:?}");
    // The mission's camera runs at 15 Hz; over the link's up time the station relays about that
    // (its 5 s window, `video_fps`, falls once the link is lost).
    assert!(
        (11.0..=16.0).contains(&stats.video_fps_link_up),
        "{stats:?}"
    );
    b.close().await;
}
