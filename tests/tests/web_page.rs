//! The web user's page as a person meets it, in Debian's Chromium through WebDriver: windows
//! of 1024 × 768 and 1920 × 1080, the campus map and real 256² and 1024² maps. One test per
//! thing a person needs of the page: to know how much is left and why the run ended; not to
//! lose the run by taking long; clicks that land where they point; markers that read on any
//! map and zoom; zoom and pan on big maps, with paths sent as paths; an end page that shows
//! what was learned; edits that survive a reload and a stray key; refusals that say why and
//! what to do; touch, pen and keyboard; names for the motions; and bad messages refused on
//! the page, nothing recorded, the run going on.
//!
//! Without `chromium` and `chromedriver` (or `../shared` for the real maps) the tests skip with
//! a message (under `CI=true` that is a failure: `.ci/run` installs them).

mod browser;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use browser::*;
use fantoccini::actions::{InputSource, MouseActions, PointerAction, WheelAction, WheelActions};
use fantoccini::{Client, Locator};
use planner::{CostMap, LatticeFile, VertexId};
use serde_json::{json, Value};

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("a tokio runtime")
}

async fn text_of(c: &Client, id: &str) -> String {
    js(
        c,
        &format!("return document.getElementById('{id}').textContent;"),
    )
    .await
    .as_str()
    .unwrap_or_default()
    .to_string()
}

async fn click(c: &Client, id: &str) {
    c.find(Locator::Id(id))
        .await
        .unwrap_or_else(|e| panic!("#{id}: {e}"))
        .click()
        .await
        .unwrap_or_else(|e| panic!("click #{id}: {e}"));
}

fn read_csv_events(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("iterations.csv")).expect("iterations.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let at = header
        .iter()
        .position(|h| *h == "event")
        .expect("an event column");
    lines
        .map(|l| l.split(',').nth(at).unwrap_or_default().to_string())
        .collect()
}

fn actions(dir: &Path) -> Vec<web_user::ActionRecord> {
    let path = dir.join("web/actions.jsonl");
    if !path.is_file() {
        return Vec::new();
    }
    web_user::read_records(&path).expect("the actions file")
}

fn finish(mut orchestrator: Reaped) {
    let status = orchestrator.0.wait().expect("the orchestrator's exit");
    assert!(status.success(), "orchestrator run --user web: {status}");
}

/// The page says how many tasks are still in play and, at the end, why the run ended: with
/// every path accepted a run of 6 iterations over 3 tasks ends after 3.
#[test]
#[ignore = "long: drives Chromium; run with --include-ignored"]
fn the_page_says_how_many_tasks_are_left_and_why_the_run_ended() {
    let Some(_one) = browser() else {
        return;
    };
    let dir = lfc_tests::fresh_dir("web_page", "progress").join("run");
    let args = [
        "--seed",
        "7",
        "--iterations",
        "6",
        "--train",
        "3",
        "--test",
        "6",
    ];
    let (orchestrator, url) = start_web_run(&dir, &args);
    let (_driver, port) = start_chromedriver();
    runtime().block_on(async {
        let client = webdriver_sized(port, (1024, 768)).await;
        let c = &client;
        c.goto(&url).await.expect("open the page");
        let mut id = 0;
        for k in 1..=3u64 {
            id = presented_after(c, id).await;
            let status = text_of(c, "status").await;
            let left = 4 - k;
            let tasks = if left == 1 { "task" } else { "tasks" };
            assert!(
                status.contains(&format!("iteration {k} of 6 · {left} {tasks} in play")),
                "iteration {k}: {status:?}"
            );
            let info = text_of(c, "info").await;
            assert!(
                info.contains("drawn from 3 tasks")
                    && info.contains(
                        "the run ends after the last iteration or as soon as no task is left"
                    ),
                "what can happen is said from the start: {info:?}"
            );
            click(c, "accept").await;
        }
        wait_for(c, "lfc.state.done", "the end of the run").await;
        let banner = text_of(c, "banner").await;
        assert!(
            banner.contains("You accepted the path of every task, so nothing was left to correct"),
            "why the run ended: {banner:?}"
        );
        let scale = text_of(c, "scale").await;
        assert!(
            scale.contains("every free cell weighs 1.00 (nothing learned about areas yet)"),
            "no corrections: no false scale: {scale:?}"
        );
        save_screenshot(c, &dir.join("web_page-ended.png")).await;
        client.close().await.expect("end the WebDriver session");
    });
    finish(orchestrator);
    let events = read_csv_events(&dir);
    assert_eq!(
        events,
        [
            "prior",
            "accepted",
            "accepted",
            "accepted",
            "no-task-left",
            "no-task-left",
            "no-task-left"
        ]
    );
}

/// A person who takes longer than `--timeout` loses that path, not the run: it is skipped and
/// recorded as such, the page says so, and the next path comes. A server that stops is said to
/// have stopped, instead of "reconnecting…" forever.
#[test]
#[ignore = "long: drives Chromium; run with --include-ignored"]
fn a_person_who_takes_too_long_skips_one_path_and_the_run_goes_on() {
    let Some(_one) = browser() else {
        return;
    };
    let out = lfc_tests::fresh_dir("web_page", "timeout");
    let dir = out.join("run");
    let args = [
        "--seed",
        "4",
        "--iterations",
        "2",
        "--train",
        "2",
        "--test",
        "1",
        "--timeout",
        "3",
    ];
    let (orchestrator, url) = start_web_run(&dir, &args);
    let (_driver, port) = start_chromedriver();
    let rt = runtime();
    rt.block_on(async {
        let (client, first) = open_page(port, (1024, 768), &url).await;
        let c = &client;
        assert!(
            text_of(c, "status").await.contains("s left for this path"),
            "the time left is shown"
        );
        // no answer: the time runs out
        wait_for(
            c,
            "document.getElementById('banner').textContent.includes('ran out')",
            "the page saying the time ran out",
        )
        .await;
        let banner = text_of(c, "banner").await;
        assert!(
            banner.contains("iteration 1") && banner.contains("skipped"),
            "{banner:?}"
        );
        let second = presented_after(c, first).await;
        assert!(second > first);
        click(c, "accept").await;
        wait_for(c, "lfc.state.done", "the end of the run").await;
        client.close().await.expect("end the WebDriver session");
    });
    finish(orchestrator);
    assert_eq!(
        read_csv_events(&dir),
        ["prior", "timed-out", "accepted"],
        "the slow answer skipped, the run went on"
    );
    let kinds: Vec<web_user::Action> = actions(&dir).iter().map(|a| a.action).collect();
    assert_eq!(kinds, [web_user::Action::Timeout, web_user::Action::Accept]);
    let answers = std::fs::read_to_string(dir.join("answers/run-run-0.jsonl")).expect("answers");
    assert!(answers.contains("\"answer\":\"timed-out\""), "{answers}");

    // The server goes away in the middle of a run: the page says so.
    let dir = out.join("killed");
    let (mut orchestrator, url) = start_web_run(&dir, &["--iterations", "3", "--train", "3"]);
    let (_driver, port) = start_chromedriver();
    rt.block_on(async {
        let (client, _) = open_page(port, (1024, 768), &url).await;
        let c = &client;
        orchestrator.0.kill().expect("kill the orchestrator");
        let _ = orchestrator.0.wait();
        wait_for(
            c,
            "lfc.state.stopped && document.getElementById('banner').textContent.includes('The server is not answering')",
            "the page saying the server stopped",
        )
        .await;
        assert_eq!(text_of(c, "status").await, "the server has stopped");
        client.close().await.expect("end the WebDriver session");
    });
}

/// The page fits windows of 1024 × 768 and 1920 × 1080 (no scrolling, nothing cut off on the
/// right), and a click lands on the cell under the pointer, on campus and on a 256² map.
#[test]
#[ignore = "long: drives Chromium; run with --include-ignored"]
fn the_layout_fits_and_a_click_lands_on_its_cell() {
    let Some(_one) = browser() else {
        return;
    };
    let out = lfc_tests::fresh_dir("web_page", "layout");
    let mut maps: Vec<(String, Option<PathBuf>)> = vec![("campus".into(), None)];
    if let Some(berlin) = lfc_tests::needs::shared_map("Berlin_1_256.map") {
        maps.push(("berlin".into(), Some(berlin)));
    }
    let rt = runtime();
    for (name, map) in maps {
        let dir = out.join(&name);
        let map_arg = map.as_ref().map(|p| p.display().to_string());
        let mut args = vec![
            "--iterations",
            "1",
            "--train",
            "1",
            "--test",
            "1",
            "--seed",
            "2",
        ];
        if let Some(m) = &map_arg {
            args.extend(["--map", m.as_str()]);
        }
        let (orchestrator, url) = start_web_run(&dir, &args);
        let lattice_path = dir.join("lattice.json");
        let (grid, _) = LatticeFile::read(&lattice_path)
            .and_then(|f| f.lattice(&lattice_path))
            .expect("the run's lattice file");
        let (_driver, port) = start_chromedriver();
        rt.block_on(async {
            for size in [(1024, 768), (1920, 1080)] {
                let (client, _) = open_page(port, size, &url).await;
                let c = &client;
                let fits = js(c, "const d = document.documentElement;
                    const over = [...document.querySelectorAll('button, aside, canvas, header')]
                      .filter((e) => e.offsetParent !== null && e.getBoundingClientRect().right > innerWidth + 0.5)
                      .map((e) => e.id || e.tagName);
                    return {scrollH: d.scrollHeight, scrollW: d.scrollWidth, h: innerHeight, w: innerWidth, over};").await;
                assert!(
                    fits["scrollH"].as_f64() <= fits["h"].as_f64()
                        && fits["scrollW"].as_f64() <= fits["w"].as_f64(),
                    "{name} at {size:?}: the page scrolls: {fits}"
                );
                assert_eq!(fits["over"], json!([]), "{name} at {size:?}: cut off on the right: {fits}");
                let path = path_points(c).await;
                let cell = cell_beside(&grid, &path, 0.5);
                click_cell(c, cell.0, cell.1, fantoccini::actions::MOUSE_BUTTON_LEFT).await;
                assert_eq!(
                    js(c, "return lfc.state.via;").await,
                    json!([[cell.0, cell.1]]),
                    "{name} at {size:?}: the via-point lands on the clicked cell"
                );
                assert_eq!(js(c, "return scrollY;").await, json!(0), "the page did not scroll");
                save_screenshot(c, &out.join(format!("web_page-{name}-{}x{}.png", size.0, size.1))).await;
                press(c, "z").await;
                client.close().await.expect("end the WebDriver session");
            }
            let (client, _) = open_page(port, (1024, 768), &url).await;
            press(&client, "a").await;
            wait_for(&client, "lfc.state.done", "the end of the run").await;
            client.close().await.expect("end the WebDriver session");
        });
        finish(orchestrator);
    }
}

async fn screen_pixel(c: &Client, x: f64, y: f64) -> [u8; 3] {
    let v = js(c, &format!("return lfc.pixelAtScreen({x}, {y});")).await;
    let n = |i: usize| v[i].as_u64().expect("a channel") as u8;
    [n(0), n(1), n(2)]
}

async fn cell_on_canvas(c: &Client, col: usize, row: usize) -> (f64, f64) {
    let p = js(c, &format!("return lfc.cellToCanvas({col}, {row});")).await;
    (p["x"].as_f64().expect("x"), p["y"].as_f64().expect("y"))
}

/// Start, goal and via-points have colours and shapes of their own, listed in a legend, and
/// keep their size on the screen at any zoom; the goal reads even inside a red area.
#[test]
#[ignore = "long: drives Chromium; run with --include-ignored"]
fn markers_are_distinct_and_keep_their_size_under_zoom() {
    let Some(_one) = browser() else {
        return;
    };
    let dir = lfc_tests::fresh_dir("web_page", "markers").join("run");
    let args = [
        "--seed",
        "7",
        "--iterations",
        "1",
        "--train",
        "2",
        "--test",
        "1",
        "--show-preferences",
    ];
    let (orchestrator, url) = start_web_run(&dir, &args);
    let (_driver, port) = start_chromedriver();
    runtime().block_on(async {
        let (client, _) = open_page(port, (1024, 768), &url).await;
        let c = &client;
        wait_for(
            c,
            "lfc.state.prefsImg && lfc.state.prefsImg.naturalWidth",
            "the preferences layer",
        )
        .await;
        let legend = js(
            c,
            "return [...document.querySelectorAll('#legend li')].map((l) => l.textContent);",
        )
        .await;
        let legend: Vec<String> = serde_json::from_value(legend).expect("legend entries");
        for what in [
            "start",
            "goal",
            "the robot's path",
            "your correction",
            "via-point",
            "area to avoid",
        ] {
            assert!(
                legend.iter().any(|l| l.contains(what)),
                "the legend names {what}: {legend:?}"
            );
        }
        let goal = js(c, "return lfc.state.present.goal;").await;
        let start = js(c, "return lfc.state.present.start;").await;
        let at = |v: &Value| {
            (
                v["col"].as_u64().expect("col") as usize,
                v["row"].as_u64().expect("row") as usize,
            )
        };
        let (g, s) = (at(&goal), at(&start));
        for zoom in 0..3 {
            // 6.4 px off the centre: inside the 16 px goal square and the 18 px start circle,
            // outside the heading arrow, at every zoom
            js(c, &format!("lfc.centreOn({}, {}); return 1;", g.0, g.1)).await;
            let (gx, gy) = cell_on_canvas(c, g.0, g.1).await;
            let gp = screen_pixel(c, gx - 4.5, gy - 4.5).await;
            js(c, &format!("lfc.centreOn({}, {}); return 1;", s.0, s.1)).await;
            let (sx, sy) = cell_on_canvas(c, s.0, s.1).await;
            let sp = screen_pixel(c, sx - 4.5, sy - 4.5).await;
            assert!(
                gp.iter().all(|&x| x < 40),
                "zoom {zoom}: the goal is black, not red: {gp:?}"
            );
            assert!(
                sp[2] > 150 && sp[0] < 60,
                "zoom {zoom}: the start is blue: {sp:?}"
            );
            press(c, "+").await;
        }
        let via = cell_beside(&CostMap::campus(), &path_points(c).await, 0.5);
        press(c, "0").await;
        click_cell(c, via.0, via.1, fantoccini::actions::MOUSE_BUTTON_LEFT).await;
        let (vx, vy) = cell_on_canvas(c, via.0 as usize, via.1 as usize).await;
        let vp = screen_pixel(c, vx - 5.0, vy).await;
        assert!(
            vp[0] > 200 && vp[1] > 200,
            "a via-point is white (yellow when selected) in a black ring, not red: {vp:?}"
        );
        save_screenshot(c, &dir.join("web_page-markers.png")).await;
        press(c, "z").await;
        press(c, "a").await;
        wait_for(c, "lfc.state.done", "the end of the run").await;
        client.close().await.expect("end the WebDriver session");
    });
    finish(orchestrator);
}

/// Berlin upsampled to 1024²: the map comes once, the weight layer only when shown, paths as
/// routes (a few kilobytes); the view zooms with the wheel, a key, a button and a pinch, and
/// pans with Shift and a drag; a correction is answered by the next path.
#[test]
#[ignore = "long: drives Chromium on a 1024 × 1024 map; run with --include-ignored"]
fn a_big_map_zooms_and_pans_and_its_paths_come_as_routes() {
    let Some(_one) = browser() else {
        return;
    };
    let out = lfc_tests::fresh_dir("web_page", "map1024");
    let Some((big, map_file)) = berlin_1024(&out) else {
        return;
    };
    let dir = out.join("run");
    let map_arg = map_file.display().to_string();
    let args = [
        "--map",
        &map_arg,
        "--iterations",
        "2",
        "--train",
        "2",
        "--test",
        "1",
        "--seed",
        "2",
    ];
    let (orchestrator, url) = start_web_run(&dir, &args);
    let (_driver, port) = start_chromedriver();
    let report = runtime().block_on(async {
        let (client, id) = open_page(port, (1920, 1080), &url).await;
        let c = &client;
        let fetched = |what: &str| format!("performance.getEntriesByType('resource').filter((e) => e.name.includes('{what}')).length");
        assert_eq!(js(c, &format!("return {};", fetched("weights.png"))).await, json!(0), "no weight layer fetched while it is not shown");
        let scale0 = js(c, "return lfc.state.scale;").await.as_f64().expect("scale");
        // the wheel, over the canvas
        let (x, y) = at_cell(c, 512, 512).await;
        let mut wheel = WheelActions::new("wheel".into());
        wheel.push(WheelAction::Scroll { duration: None, x: x as i64, y: y as i64, delta_x: 0, delta_y: -400 });
        c.perform_actions(wheel).await.expect("the wheel");
        let scale1 = wait_for(c, &format!("lfc.state.scale > {scale0} && lfc.state.scale"), "zoom by the wheel").await.as_f64().expect("scale");
        press(c, "+").await;
        let scale2 = js(c, "return lfc.state.scale;").await.as_f64().expect("scale");
        assert!(scale2 > scale1, "the + key zooms in");
        click(c, "zoom-in").await;
        let scale3 = js(c, "return lfc.state.scale;").await.as_f64().expect("scale");
        assert!(scale3 > scale2, "the button zooms in");
        // Shift and a drag pan
        let ox = js(c, "return lfc.state.ox;").await.as_f64().expect("ox");
        let pan = MouseActions::new("mouse".into())
            .then(PointerAction::MoveTo { duration: None, x: 700.0, y: 500.0 })
            .then(PointerAction::Down { button: fantoccini::actions::MOUSE_BUTTON_MIDDLE })
            .then(PointerAction::MoveTo { duration: Some(Duration::from_millis(100)), x: 900.0, y: 500.0 })
            .then(PointerAction::Up { button: fantoccini::actions::MOUSE_BUTTON_MIDDLE });
        c.perform_actions(pan).await.expect("pan with the middle button");
        let ox2 = js(c, "return lfc.state.ox;").await.as_f64().expect("ox");
        assert!((ox2 - ox - 200.0).abs() < 2.0, "panned by 200 px: {ox} → {ox2}");
        // a pinch: two fingers moving apart
        let finger = |id: &str, from: f64, to: f64| {
            fantoccini::actions::TouchActions::new(id.into())
                .then(PointerAction::MoveTo { duration: None, x: from, y: 500.0 })
                .then(PointerAction::Down { button: fantoccini::actions::MOUSE_BUTTON_LEFT })
                .then(PointerAction::MoveTo { duration: Some(Duration::from_millis(200)), x: to, y: 500.0 })
                .then(PointerAction::Up { button: fantoccini::actions::MOUSE_BUTTON_LEFT })
        };
        let before = js(c, "return lfc.state.scale;").await.as_f64().expect("scale");
        let pinch = fantoccini::actions::Actions::from(finger("f1", 650.0, 550.0)).and(finger("f2", 750.0, 850.0));
        c.perform_actions(pinch).await.expect("a pinch");
        let after = js(c, "return lfc.state.scale;").await.as_f64().expect("scale");
        assert!(after > before * 1.5, "a pinch zooms in: {before} → {after}");
        assert_eq!(js(c, "return lfc.state.via.length + (lfc.state.stroke ? 1 : 0);").await, json!(0), "a pinch edits nothing");
        press(c, "0").await;
        // a correction: a via-point beside the path
        let path = path_points(c).await;
        let cell = cell_beside(&big, &path, 0.5);
        for _ in 0..3 {
            press(c, "+").await;
        }
        click_cell(c, cell.0, cell.1, fantoccini::actions::MOUSE_BUTTON_LEFT).await;
        assert!(previewed(c).await, "the via-point {cell:?} snaps");
        press(c, "\u{E007}").await;
        presented_after(c, id).await;
        let bytes = js(c, "return lfc.messageBytes;").await;
        assert_eq!(js(c, &format!("return {};", fetched("map.png"))).await, json!(1), "the map is fetched once");
        let present = bytes["present"].as_u64().expect("a present message");
        assert!(present < 30_000, "a path comes as a route: the present message is {present} bytes");
        press(c, "a").await;
        wait_for(c, "lfc.state.done", "the end of the run").await;
        let timings = js(c, "return lfc.timings;").await;
        save_screenshot(c, &out.join("web_page-1024.png")).await;
        client.close().await.expect("end the WebDriver session");
        json!({"message_bytes": bytes, "submit_to_next_path_drawn_ms": timings["submitToDrawnMs"], "preview_ms": timings["previewMs"]})
    });
    finish(orchestrator);
    println!("1024² map (Berlin upsampled 4×): {report}");
}

/// The end page shows the final learned motion weights (those of `learned_weights.json`) and
/// the final cell weights with their scale; the summary is in view and the editing hint gone.
/// In study mode the run's summary compares the learned cell weights with the ones shown.
#[test]
#[ignore = "long: drives Chromium; run with --include-ignored"]
fn the_end_page_shows_what_was_learned() {
    let Some(_one) = browser() else {
        return;
    };
    let dir = lfc_tests::fresh_dir("web_page", "end").join("run");
    let args = [
        "--seed",
        "3",
        "--iterations",
        "2",
        "--train",
        "3",
        "--test",
        "2",
        "--show-preferences",
    ];
    let (orchestrator, url) = start_web_run(&dir, &args);
    let (_driver, port) = start_chromedriver();
    let shown = runtime().block_on(async {
        let client = webdriver_sized(port, (1024, 768)).await;
        let c = &client;
        c.goto(&url).await.expect("open the page");
        let mut id = 0;
        for _ in 0..2 {
            id = presented_after(c, id).await;
            let path = path_points(c).await;
            let cell = cell_beside(&CostMap::campus(), &path, 0.5);
            click_cell(c, cell.0, cell.1, fantoccini::actions::MOUSE_BUTTON_LEFT).await;
            assert!(previewed(c).await, "the via-point {cell:?} snaps");
            press(c, "\u{E007}").await;
        }
        wait_for(c, "lfc.state.done && lfc.state.weightsFor === 'final' && lfc.state.weightsImg && lfc.state.weightsImg.naturalWidth", "the end page").await;
        let end = js(c, "const b = document.getElementById('banner').getBoundingClientRect();
            return {banner: [b.top, b.bottom, innerHeight], hint: document.getElementById('hint').offsetParent === null,
              buttons: document.querySelector('.buttons').offsetParent === null,
              title: document.getElementById('motions-title').textContent,
              bars: [...document.querySelectorAll('#motions .bar')].map((b) => Number(b.dataset.value))};").await;
        save_screenshot(c, &dir.join("web_page-end.png")).await;
        client.close().await.expect("end the WebDriver session");
        end
    });
    finish(orchestrator);
    let banner = &shown["banner"];
    assert!(
        banner[0].as_f64() >= Some(0.0) && banner[1].as_f64() <= banner[2].as_f64(),
        "the thank-you summary is in view: {shown}"
    );
    assert_eq!(shown["hint"], json!(true), "the editing hint is gone");
    assert_eq!(
        shown["buttons"],
        json!(true),
        "the editing buttons are gone"
    );
    assert_eq!(shown["title"], json!("Final learned motion weights"));
    let learned: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("weights/run-run-0/learned_weights.json"))
            .expect("learned_weights.json"),
    )
    .expect("JSON");
    let u: Vec<f64> = learned["primitives"]
        .as_array()
        .map(|m| m.iter().filter_map(|x| x["weight"].as_f64()).collect())
        .expect("the learned motion weights");
    let bars: Vec<f64> = serde_json::from_value(shown["bars"].clone()).expect("bars");
    assert_eq!(bars, u, "the end page's motion weights are u^K");
    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("summary.json")).expect("summary.json"),
    )
    .expect("JSON");
    assert!(
        summary["cells_compared"].as_u64() > Some(0),
        "study mode: the learned cell weights are compared with the ones shown: {summary}"
    );
}

/// An edit in progress survives a reload, a stray `A` asks before it throws an edit away, and
/// the page's time from display to answer runs from the first display, across the reload.
#[test]
#[ignore = "long: drives Chromium; run with --include-ignored"]
fn an_edit_survives_a_reload_and_a_stray_accept_asks_first() {
    let Some(_one) = browser() else {
        return;
    };
    let dir = lfc_tests::fresh_dir("web_page", "edits").join("run");
    let args = [
        "--seed",
        "5",
        "--iterations",
        "1",
        "--train",
        "1",
        "--test",
        "1",
    ];
    let (orchestrator, url) = start_web_run(&dir, &args);
    let (_driver, port) = start_chromedriver();
    let (via, before_reload_ms) = runtime().block_on(async {
        let (client, id) = open_page(port, (1024, 768), &url).await;
        let c = &client;
        let opened = Instant::now();
        let path = path_points(c).await;
        let a = cell_beside(&CostMap::campus(), &path, 0.3);
        let b = cell_beside(&CostMap::campus(), &path, 0.7);
        click_cell(c, a.0, a.1, fantoccini::actions::MOUSE_BUTTON_LEFT).await;
        click_cell(c, b.0, b.1, fantoccini::actions::MOUSE_BUTTON_LEFT).await;
        press(c, "a").await;
        assert_eq!(
            js(c, "return document.getElementById('confirm').hidden;").await,
            json!(false),
            "a stray A asks first"
        );
        click(c, "confirm-no").await;
        assert_eq!(
            js(c, "return [lfc.state.present.id, lfc.state.via];").await,
            json!([id, [[a.0, a.1], [b.0, b.1]]]),
            "the edit is kept"
        );
        tokio::time::sleep(Duration::from_millis(1500)).await;
        let before = opened.elapsed().as_secs_f64() * 1e3;
        c.refresh().await.expect("reload");
        presented_after(c, 0).await;
        assert_eq!(
            js(c, "return lfc.state.via;").await,
            json!([[a.0, a.1], [b.0, b.1]]),
            "the via-points are back after the reload"
        );
        assert!(previewed(c).await, "and snapped again");
        press(c, "\u{E007}").await;
        wait_for(c, "lfc.state.done", "the end of the run").await;
        client.close().await.expect("end the WebDriver session");
        (vec![a, b], before)
    });
    finish(orchestrator);
    let done = actions(&dir);
    assert_eq!(done.len(), 1);
    match &done[0].edit {
        Some(web_user::Edit::Via(v)) => {
            assert_eq!(v, &[[via[0].0, via[0].1], [via[1].0, via[1].1]])
        }
        other => panic!("the edit sent: {other:?}"),
    }
    let page_ms = done[0].page_display_to_submit_ms.expect("the page's time");
    assert!(
        page_ms >= before_reload_ms,
        "the page's time ({page_ms:.0} ms) runs from the first display, across the reload ({before_reload_ms:.0} ms before it)"
    );
    assert!(
        page_ms <= done[0].display_to_submit_ms + 1000.0,
        "{page_ms} vs the server's {}",
        done[0].display_to_submit_ms
    );
}

/// A via-point the robot cannot pass (beside a wall) is refused with the reason and a cell that
/// works, offered as a button; taking it snaps.
#[test]
#[ignore = "long: drives Chromium; run with --include-ignored"]
fn a_refused_via_point_says_why_and_offers_a_cell_that_works() {
    let Some(_one) = browser() else {
        return;
    };
    let dir = lfc_tests::fresh_dir("web_page", "refused").join("run");
    let args = [
        "--seed",
        "2",
        "--iterations",
        "1",
        "--train",
        "1",
        "--test",
        "1",
    ];
    let (orchestrator, url) = start_web_run(&dir, &args);
    let lattice_path = dir.join("lattice.json");
    let (map, lattice) = LatticeFile::read(&lattice_path)
        .and_then(|f| f.lattice(&lattice_path))
        .expect("the run's lattice file");
    let (map, lattice) = (std::sync::Arc::new(map), std::sync::Arc::new(lattice));
    let snapper = web_user::Snapper::new(map.clone(), lattice.clone());
    let (_driver, port) = start_chromedriver();
    runtime().block_on(async {
        let (client, _) = open_page(port, (1024, 768), &url).await;
        let c = &client;
        let p = js(
            c,
            "return [lfc.state.present.start, lfc.state.present.goal, lfc.state.present.u];",
        )
        .await;
        let vertex = |v: &Value| -> VertexId {
            lattice
                .vertex(planner::Pose {
                    col: v["col"].as_u64().expect("col") as usize,
                    row: v["row"].as_u64().expect("row") as usize,
                    heading: v["heading"].as_u64().expect("heading") as usize,
                })
                .expect("a vertex")
        };
        let task = (vertex(&p[0]), vertex(&p[1]));
        let u: Vec<f64> = serde_json::from_value(p[2].clone()).expect("u");
        let w = vec![1.0; map.width() * map.height()];
        // a free cell beside a wall that snaps to no path, with a cell offered instead
        let refused = (0..map.height() as i64)
            .flat_map(|r| (0..map.width() as i64).map(move |c| (c, r)))
            .filter(|&(col, row)| map.is_free(col, row))
            .find_map(|(col, row)| {
                match snapper.snap(&web_user::Edit::Via(vec![[col, row]]), task, &w, &u) {
                    Err(e) => e.suggestion().map(|s| ((col, row), s, e.to_string())),
                    Ok(_) => None,
                }
            })
            .expect("a free cell that snaps to no path, with a suggestion");
        let ((col, row), (_, cell), reason) = refused;
        for _ in 0..3 {
            press(c, "+").await;
        }
        // bring the cell into view: the keyboard cursor pans the view to it
        js(c, &format!("lfc.state.cursor = [{col}, {row}]; return 1;")).await;
        press(c, "\u{E012}").await; // ArrowLeft
        press(c, "\u{E014}").await; // ArrowRight
        click_cell(c, col, row, fantoccini::actions::MOUSE_BUTTON_LEFT).await;
        assert!(
            !previewed(c).await,
            "the via-point at ({col}, {row}) is refused"
        );
        let error = text_of(c, "error").await;
        assert!(
            error.contains(&reason),
            "the page says why: {error:?} (the snapper: {reason:?})"
        );
        let offer = text_of(c, "suggest-use").await;
        assert_eq!(
            offer,
            format!("Move via-point 1 to column {}, row {}", cell[0], cell[1])
        );
        click(c, "suggest-use").await;
        assert!(previewed(c).await, "the offered cell snaps");
        assert_eq!(js(c, "return lfc.state.via;").await, json!([cell]));
        save_screenshot(c, &dir.join("web_page-suggestion.png")).await;
        press(c, "\u{E007}").await;
        wait_for(c, "lfc.state.done", "the end of the run").await;
        client.close().await.expect("end the WebDriver session");
    });
    finish(orchestrator);
}

/// A finger draws a stroke and a pen places a via-point (W3C pointer actions of type `touch`
/// and `pen`); the keyboard alone places a via-point at its cursor; the canvas is labelled for
/// a screen reader; the motions are named in words.
#[test]
#[ignore = "long: drives Chromium; run with --include-ignored"]
fn touch_pen_and_keyboard_edit_and_the_motions_are_named() {
    let Some(_one) = browser() else {
        return;
    };
    let dir = lfc_tests::fresh_dir("web_page", "touch").join("run");
    let args = [
        "--seed",
        "6",
        "--iterations",
        "3",
        "--train",
        "3",
        "--test",
        "1",
    ];
    let (orchestrator, url) = start_web_run(&dir, &args);
    let (_driver, port) = start_chromedriver();
    let cursor = runtime().block_on(async {
        let (client, id1) = open_page(port, (1024, 768), &url).await;
        let c = &client;
        let label = js(c, "const m = document.getElementById('map'); return [m.getAttribute('role'), m.getAttribute('aria-label')];").await;
        assert_eq!(label[0], json!("application"));
        assert!(label[1].as_str().is_some_and(|l| l.contains("V or Space places a via-point")), "{label}");
        let bars = js(c, "return [...document.querySelectorAll('#motions .bar .text')].map((t) => t.textContent);").await;
        let bars: Vec<String> = serde_json::from_value(bars).expect("bars");
        assert!(bars.iter().any(|b| b.starts_with("straight ahead")), "{bars:?}");
        assert!(bars.iter().any(|b| b.starts_with("left turn: ") && b.contains("to the left")), "{bars:?}");
        assert!(bars.iter().any(|b| b.starts_with("right turn: ") && b.contains("to the right")), "{bars:?}");
        // a finger draws a stroke from the start past a cell beside the path to the goal
        let path = path_points(c).await;
        let beside = cell_beside(&CostMap::campus(), &path, 0.5);
        let (s, g) = (path[0], *path.last().expect("a goal"));
        let mid = (beside.0 as f64 + 0.5, beside.1 as f64 + 0.5);
        let mut stroke = Vec::new();
        for (from, to) in [(s, mid), (mid, g)] {
            for i in 0..12 {
                let t = i as f64 / 12.0;
                stroke.push((from.0 + t * (to.0 - from.0), from.1 + t * (to.1 - from.1)));
            }
        }
        stroke.push(g);
        drag_with(c, &stroke, Pointer::Touch).await;
        wait_for(c, "lfc.state.stroke && lfc.state.stroke.length > 5", "a stroke drawn by a finger").await;
        assert!(previewed(c).await, "the finger's stroke snaps");
        assert!(js(c, "return lfc.busyShown;").await.as_u64() >= Some(1), "the page showed it was snapping");
        press(c, "\u{E007}").await;
        // a pen taps a via-point
        let id2 = presented_after(c, id1).await;
        let path = path_points(c).await;
        let beside = cell_beside(&CostMap::campus(), &path, 0.5);
        let (x, y) = at_cell(c, beside.0, beside.1).await;
        perform(c, Pointer::Pen, vec![
            PointerAction::MoveTo { duration: None, x, y },
            PointerAction::Down { button: fantoccini::actions::MOUSE_BUTTON_LEFT },
            PointerAction::Up { button: fantoccini::actions::MOUSE_BUTTON_LEFT },
        ]).await;
        assert_eq!(js(c, "return lfc.state.via;").await, json!([[beside.0, beside.1]]), "a pen tap places a via-point");
        assert!(previewed(c).await);
        press(c, "\u{E007}").await;
        // the keyboard: arrows move the cursor, V places a via-point there
        presented_after(c, id2).await;
        let path = path_points(c).await;
        let target = cell_beside(&CostMap::campus(), &path, 0.5);
        press(c, "\u{E014}").await; // ArrowRight: the cursor appears
        let mut at = js(c, "return lfc.state.cursor;").await;
        let mut steps = 0;
        while at != json!([target.0, target.1]) && steps < 400 {
            let (col, row) = (at[0].as_i64().expect("col"), at[1].as_i64().expect("row"));
            let key = if col < target.0 { "\u{E014}" } else if col > target.0 { "\u{E012}" } else if row < target.1 { "\u{E015}" } else { "\u{E013}" };
            press(c, key).await;
            at = js(c, "return lfc.state.cursor;").await;
            steps += 1;
        }
        press(c, "v").await;
        assert_eq!(js(c, "return lfc.state.via;").await, json!([[target.0, target.1]]), "V places a via-point at the cursor");
        assert!(previewed(c).await);
        press(c, "\u{E007}").await;
        wait_for(c, "lfc.state.done", "the end of the run").await;
        client.close().await.expect("end the WebDriver session");
        target
    });
    finish(orchestrator);
    let done = actions(&dir);
    let kinds: Vec<web_user::Action> = done.iter().map(|a| a.action).collect();
    use web_user::Action::{Stroke, Via};
    assert_eq!(kinds, [Stroke, Via, Via]);
    assert_eq!(
        done[2].edit,
        Some(web_user::Edit::Via(vec![[cursor.0, cursor.1]]))
    );
}

/// Messages the server cannot take are refused with the reason on the page, nothing is
/// recorded, and the run goes on: text that is not a message, a via-point off the map, an
/// edit for a path no longer presented, a stroke of too many points.
#[test]
#[ignore = "long: drives Chromium; run with --include-ignored"]
fn bad_messages_are_refused_on_the_page_and_change_nothing() {
    let Some(_one) = browser() else {
        return;
    };
    let dir = lfc_tests::fresh_dir("web_page", "bad").join("run");
    let args = [
        "--seed",
        "8",
        "--iterations",
        "1",
        "--train",
        "1",
        "--test",
        "1",
    ];
    let (orchestrator, url) = start_web_run(&dir, &args);
    let (_driver, port) = start_chromedriver();
    runtime().block_on(async {
        let (client, id) = open_page(port, (1024, 768), &url).await;
        let c = &client;
        let send = |m: String| format!("lfc.ws.send({m}); return 1;");
        js(c, &send("'{\"type\": \"submit\", \"id\": '".into())).await;
        wait_for(c, "document.getElementById('error').textContent.includes('malformed')", "a malformed message refused").await;
        js(c, &send(format!("JSON.stringify({{type: 'submit', id: {id}, edit: {{via: [[-3, 5]]}}}})"))).await;
        wait_for(c, "document.getElementById('error').textContent.includes('off the map')", "an edit off the map refused").await;
        js(c, &send(format!("JSON.stringify({{type: 'submit', id: {}, edit: {{via: [[3, 5]]}}}})", id + 7))).await;
        wait_for(c, "document.getElementById('error').textContent.includes('not the one presented now')", "a stale edit refused").await;
        js(c, &send("JSON.stringify({type: 'submit', id: ".to_string() + &id.to_string() + ", edit: {stroke: Array.from({length: 20001}, (_, i) => [1 + (i % 50) * 0.5, 1.5])}})")).await;
        wait_for(c, "document.getElementById('error').textContent.includes('at most 20000')", "a stroke too large refused").await;
        js(c, "lfc.state.seq += 1; lfc.ws.send(JSON.stringify({type: 'preview', seq: lfc.state.seq, id: 999, edit: {via: [[3, 5]]}})); return 1;").await;
        wait_for(c, "lfc.state.previewError && lfc.state.previewError.includes('no longer presented')", "a stale preview refused").await;
        assert_eq!(js(c, "return lfc.state.present.id;").await, json!(id), "the run goes on with the same path");
        assert!(actions(&dir).is_empty(), "nothing recorded");
        press(c, "a").await;
        wait_for(c, "lfc.state.done", "the end of the run").await;
        client.close().await.expect("end the WebDriver session");
    });
    finish(orchestrator);
    let kinds: Vec<web_user::Action> = actions(&dir).iter().map(|a| a.action).collect();
    assert_eq!(
        kinds,
        [web_user::Action::Accept],
        "only the accept was recorded"
    );
}
