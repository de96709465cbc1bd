//! `graspsynth view`: the page's embedded data against the table, the
//! committed viewer bundle against tools/view/build.sh, and a screenshot of
//! the page in headless Chromium (Debian's `chromium`, installed by
//! tools/view/install-chromium.sh when missing) that must show the object
//! and the hand in their colours — while the same page without WebGL (a
//! blank canvas) must fail that check — and the page's DOM in Chromium
//! opened at a chosen grasp and pose (its numbers against the table).

mod common;

use base64::Engine;
use common::{root, solve_top, tmpdir};
use graspsynth::render::{FINGER_MATERIALS, MATERIALS};

use std::path::{Path, PathBuf};
use std::process::Command;

/// tasks/spatial_box.toml solved once (K = 2) for the tests of this file,
/// and its page in `<dir>/view`: (table, table.json, page).
fn spatial_box_page() -> &'static (graspsynth::table::TableFile, PathBuf, PathBuf) {
    static PAGE: std::sync::OnceLock<(graspsynth::table::TableFile, PathBuf, PathBuf)> =
        std::sync::OnceLock::new();
    PAGE.get_or_init(|| {
        let out = tmpdir("view_spatial_box");
        let (table, _) = solve_top(&root().join("tasks/spatial_box.toml"), 2, &out);
        let json = out.join("table.json");
        let w = graspsynth::view::write_view(&json, &out.join("view"), None).unwrap();
        assert_eq!(w.grasps, table.grasps.len());
        (table, json, w.page)
    })
}

/// The JSON embedded in a page.
fn page_data(html: &str) -> serde_json::Value {
    let start = r#"<script id="graspsynth-data" type="application/json">"#;
    let a = html.find(start).expect("the data element") + start.len();
    let b = a + html[a..].find("</script>").unwrap();
    serde_json::from_str(&html[a..b]).unwrap()
}

#[test]
fn page_embeds_each_grasp_scene_and_numbers() {
    let (table, json, page) = spatial_box_page();
    let dir = page.parent().unwrap();
    for f in graspsynth::view::VIEWER_FILES {
        assert!(dir.join(f).is_file(), "{f} next to the page");
    }
    let js = std::fs::read_to_string(dir.join("view.min.js")).unwrap();
    assert!(js.contains("three.js") && js.contains("SPDX-License-Identifier: MIT"));
    let html = std::fs::read_to_string(page).unwrap();
    // No network: nothing is loaded from anywhere but the directory.
    assert!(!html.contains("http://") && !html.contains("https://"));
    assert!(html.contains(r#"<script src="view.min.js"></script>"#));
    let d = page_data(&html);
    assert_eq!(d["format"], graspsynth::view::VIEW_FORMAT);
    let grasps = d["grasps"].as_array().unwrap();
    assert_eq!(grasps.len(), table.grasps.len());
    assert!(!grasps.is_empty());
    for (i, g) in table.grasps.iter().enumerate() {
        let shown = &d["table"]["grasps"][i];
        assert_eq!(shown["rank"].as_u64().unwrap() as usize, g.rank);
        assert_eq!(shown["rho"].as_f64().unwrap(), g.rho);
        assert_eq!(
            shown["binding"]["pose"].as_u64().unwrap() as usize,
            g.binding.pose
        );
        // The binding joints: those whose worst |tau| is rho.
        let bj: Vec<usize> = grasps[i]["binding_joints"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap() as usize)
            .collect();
        assert!(!bj.is_empty());
        for k in 0..g.worst_torque.len() {
            let at_rho = (g.worst_torque[k] - g.rho).abs() <= 1e-6 * g.rho;
            assert_eq!(
                bj.contains(&k),
                at_rho,
                "joint {k}: {:?} rho {}",
                g.worst_torque,
                g.rho
            );
        }
        // The scene is exactly what `render --scene OUT.glb` writes.
        let glb = base64::engine::general_purpose::STANDARD
            .decode(grasps[i]["glb"].as_str().unwrap())
            .unwrap();
        assert_eq!(
            glb,
            graspsynth::render::render_glb(table, g.rank, None).unwrap()
        );
        let (gj, _) = graspsynth::gltf::parse_glb(&glb).unwrap();
        assert_eq!(gj["scenes"].as_array().unwrap().len(), g.poses.len());
    }
    // --top limits the grasps on the page.
    let top1 = tmpdir("view_top1");
    let w = graspsynth::view::write_view(json, &top1, Some(1)).unwrap();
    let d1 = page_data(&std::fs::read_to_string(&w.page).unwrap());
    assert_eq!(d1["grasps"].as_array().unwrap().len(), 1);
    std::fs::remove_dir_all(&top1).ok();
}

#[test]
fn planar_page_embeds_the_svg() {
    let out = tmpdir("view_planar");
    let task = common::variant("paper_case1.toml", &common::COARSE, "view_planar");
    let (table, _) = solve_top(&task, 2, &out);
    let w = graspsynth::view::write_view(&out.join("table.json"), &out.join("view"), None).unwrap();
    let d = page_data(&std::fs::read_to_string(&w.page).unwrap());
    assert_eq!(d["table"]["mode"], "planar");
    assert_eq!(d["grasps"].as_array().unwrap().len(), table.grasps.len());
    for (i, g) in table.grasps.iter().enumerate() {
        assert_eq!(
            d["grasps"][i]["svg"].as_str().unwrap(),
            graspsynth::render::render_svg(&table, g.rank).unwrap()
        );
    }
    std::fs::remove_file(task).ok();
    std::fs::remove_dir_all(&out).ok();
}

fn skip_node() -> bool {
    std::env::var("GRASPSYNTH_SKIP_NODE").is_ok_and(|v| v == "1")
}

/// The committed bundle (crates/graspsynth/vendor/view.min.js) is what
/// tools/view/build.sh makes from tools/view/src/viewer.js and the pinned
/// three.js: a change of the viewer source must come with a rebuild.
#[test]
fn committed_viewer_bundle_is_the_build_of_its_source() {
    if skip_node() {
        eprintln!("GRASPSYNTH_SKIP_NODE=1: the viewer bundle is not rebuilt");
        return;
    }
    let out = tmpdir("view_bundle");
    let st = Command::new("bash")
        .arg(root().join("tools/view/build.sh"))
        .env("OUT", &out)
        .status()
        .expect("bash must be on PATH");
    assert!(
        st.success(),
        "tools/view/build.sh failed (it needs node and npm; or set GRASPSYNTH_SKIP_NODE=1)"
    );
    for f in graspsynth::view::VIEWER_FILES {
        let built = std::fs::read(out.join(f)).unwrap();
        let committed = std::fs::read(root().join("crates/graspsynth/vendor").join(f)).unwrap();
        assert!(
            built == committed,
            "crates/graspsynth/vendor/{f} is not the build of tools/view: run tools/view/build.sh and commit"
        );
    }
    std::fs::remove_dir_all(&out).ok();
}

/// Headless Chromium: `chromium` on PATH (or $GRASPSYNTH_CHROMIUM), else
/// installed with tools/view/install-chromium.sh. None when it cannot be
/// (the reason printed) or GRASPSYNTH_SKIP_BROWSER=1.
fn chromium() -> Option<PathBuf> {
    if std::env::var("GRASPSYNTH_SKIP_BROWSER").is_ok_and(|v| v == "1") {
        eprintln!("GRASPSYNTH_SKIP_BROWSER=1: the page is not drawn in Chromium");
        return None;
    }
    if let Some(p) = std::env::var_os("GRASPSYNTH_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let find = || {
        std::env::var_os("PATH").and_then(|paths| {
            std::env::split_paths(&paths)
                .map(|d| d.join("chromium"))
                .find(|p| p.is_file())
        })
    };
    if let Some(p) = find() {
        return Some(p);
    }
    let script = root().join("tools/view/install-chromium.sh");
    let ok = Command::new("bash")
        .arg(&script)
        .status()
        .is_ok_and(|s| s.success());
    match find() {
        Some(p) if ok => Some(p),
        _ => {
            eprintln!(
                "SKIPPED: Chromium is not installed and {} could not install it (Debian's `chromium` package; needs apt and root): the page is not drawn",
                script.display()
            );
            None
        }
    }
}

/// Run headless Chromium on `url` (1200 x 800 CSS px, software WebGL) with
/// `extra` flags (`--screenshot=...` or `--dump-dom`); returns stdout.
/// `profile` is a fresh profile directory (removed after).
fn chromium_run(chromium: &Path, url: &str, profile: &Path, extra: &[String]) -> String {
    let o = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--no-first-run",
            "--disable-extensions",
            "--disable-dev-shm-usage",
            "--hide-scrollbars",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--window-size=1200,800",
            "--force-device-scale-factor=1",
            "--virtual-time-budget=5000",
        ])
        .args(extra)
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(url)
        .output()
        .expect("run chromium");
    assert!(
        o.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    std::fs::remove_dir_all(profile).ok();
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn file_url(page: &Path) -> String {
    format!("file://{}", page.canonicalize().unwrap().display())
}

/// Screenshot `page` with `extra` Chromium flags into `png`.
fn screenshot(chromium: &Path, page: &Path, png: &Path, extra: &[&str]) {
    let mut flags: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
    flags.push(format!("--screenshot={}", png.display()));
    chromium_run(
        chromium,
        &file_url(page),
        &png.with_extension("profile"),
        &flags,
    );
    assert!(
        png.is_file(),
        "chromium wrote no screenshot {}",
        png.display()
    );
}

/// RGB pixels of a PNG, (width, height, rgb).
fn read_png(path: &Path) -> (usize, usize, Vec<[u8; 3]>) {
    let mut dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    dec.set_transformations(png::Transformations::normalize_to_color8());
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).unwrap();
    let ch = info.color_type.samples();
    let px = buf[..info.buffer_size()]
        .chunks(ch)
        .map(|c| match ch {
            1 | 2 => [c[0]; 3],
            _ => [c[0], c[1], c[2]],
        })
        .collect();
    (info.width as usize, info.height as usize, px)
}

/// Hue (degrees) and saturation (HSV) of an 8-bit RGB pixel.
fn hue_sat(p: [u8; 3]) -> (f64, f64) {
    let [r, g, b] = p.map(|x| x as f64 / 255.0);
    let mx = r.max(g).max(b);
    let mn = r.min(g).min(b);
    let d = mx - mn;
    if mx <= 0.0 || d <= 0.0 {
        return (0.0, 0.0);
    }
    let h = if mx == r {
        60.0 * ((g - b) / d).rem_euclid(6.0)
    } else if mx == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    (h, d / mx)
}

/// The hue of a scene material as the page shows it (its sRGB colour).
fn material_hue(name: &str) -> f64 {
    let c = MATERIALS.iter().find(|m| m.0 == name).unwrap().1;
    let hex = graspsynth::view::srgb_hex(c);
    let v = |i: usize| u8::from_str_radix(&hex[1 + 2 * i..3 + 2 * i], 16).unwrap();
    hue_sat([v(0), v(1), v(2)]).0
}

/// Pixels of the 3D view (right of the 420 px side panel, below the pose
/// bar) classified by nearest material hue (within 15 degrees, saturation
/// at least 0.08: shading changes brightness, not hue): (object pixels,
/// pixels of each finger) of a hand with `fingers` fingers, and the size of
/// the region.
fn count_colours(img: &(usize, usize, Vec<[u8; 3]>), fingers: usize) -> (usize, Vec<usize>, usize) {
    let (w, h, px) = img;
    let mut names = vec!["object", "force", "cone"];
    names.extend(FINGER_MATERIALS.iter().take(fingers));
    let hues: Vec<f64> = names.iter().map(|n| material_hue(n)).collect();
    let mut counts = vec![0usize; names.len()];
    let mut region = 0;
    for y in 50..*h {
        for x in 440..*w {
            region += 1;
            let (hu, s) = hue_sat(px[y * w + x]);
            if s < 0.08 {
                continue;
            }
            let dist = |a: f64| {
                let d = (hu - a).abs();
                d.min(360.0 - d)
            };
            let (k, d) = hues
                .iter()
                .enumerate()
                .map(|(k, &a)| (k, dist(a)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            if d <= 15.0 {
                counts[k] += 1;
            }
        }
    }
    (counts[0], counts[3..].to_vec(), region)
}

/// The screenshot shows the object and the hand: at least 1% of the 3D
/// view in the object's colour and 1% in the fingers' colours, every finger
/// seen (0.01%: a finger may be mostly behind the object).
fn shows_object_and_hand(obj: usize, fingers: &[usize], region: usize) -> bool {
    let min = region / 100;
    obj >= min
        && fingers.iter().sum::<usize>() >= min
        && fingers.iter().all(|&f| f >= region / 10_000)
}

#[test]
fn blank_view_fails_the_colour_check() {
    // A uniform background (the page's #f2f2f2) and a uniform grey.
    for c in [[0xf2u8; 3], [0x80; 3]] {
        let img = (1200, 800, vec![c; 1200 * 800]);
        let (o, f, r) = count_colours(&img, 3);
        assert!(!shows_object_and_hand(o, &f, r));
    }
}

#[test]
fn headless_chromium_screenshot_shows_object_and_hand() {
    let Some(chromium) = chromium() else {
        return;
    };
    let (table, _, page) = spatial_box_page();
    let out = tmpdir("view_shot");
    let nf = table.fingers.len();
    let png = out.join("view.png");
    let blank = out.join("blank.png");
    // The page opened at the last grasp's B_r (the hash a pose slider
    // change writes): its screenshot and its DOM after the script ran (the
    // numbers it shows); at the same time the page without WebGL (a blank
    // 3D view).
    let last = table.grasps.last().unwrap();
    let url = format!("{}#grasp={}&pose=0", file_url(page), last.rank);
    let mut dom = String::new();
    std::thread::scope(|s| {
        s.spawn(|| {
            screenshot(
                &chromium,
                page,
                &blank,
                &["--disable-webgl", "--disable-3d-apis"],
            )
        });
        dom = chromium_run(
            &chromium,
            &url,
            &out.join("view.profile"),
            &[
                "--dump-dom".into(),
                format!("--screenshot={}", png.display()),
            ],
        );
    });
    let img = read_png(&png);
    assert_eq!((img.0, img.1), (1200, 800));
    let (o, f, r) = count_colours(&img, nf);
    eprintln!(
        "screenshot {}: object {o} px, fingers {f:?} px of {r}",
        png.display()
    );
    assert!(
        shows_object_and_hand(o, &f, r),
        "the screenshot {} does not show the object ({o} px) and the hand ({f:?} px) of {r}",
        png.display()
    );
    // The DOM: the grasp and pose asked for, the glTF scene of that pose on
    // screen, and the grasp's numbers.
    let body = &dom[dom.find("<body").expect("a body")..];
    let body = &body[..body.find('>').unwrap()];
    for attr in [
        "data-ready=\"1\"".to_string(),
        format!("data-grasp=\"{}\"", last.rank),
        "data-pose=\"0\"".into(),
        "data-scene=\"pose_0\"".into(),
    ] {
        assert!(body.contains(&attr), "{attr} not in {body}");
    }
    let n_poses = last.poses.len();
    assert!(dom.contains(&format!("pose 0 of {} (B_r)", n_poses - 1)));
    assert!(dom.contains(&format!("<th>rank</th><td>{}</td>", last.rank)));
    assert!(dom.contains(&format!("<th>rho</th><td>{:.6} N m", last.rho)));
    let at_rho: Vec<&str> = (0..table.joints.len())
        .filter(|&k| (last.worst_torque[k] - last.rho).abs() <= 1e-6 * last.rho)
        .map(|k| table.joints[k].as_str())
        .collect();
    assert!(
        dom.contains(&format!("</th><td>{}</td>", at_rho.join(", "))),
        "binding joints {at_rho:?}"
    );
    let b = &last.binding;
    assert!(dom.contains(&format!(
        "pose {}, acceleration vertex {}, force vertex {}",
        b.pose, b.acc, b.force
    )));
    let f4 = |v: &[f64; 3]| format!("[{:.4}, {:.4}, {:.4}]", v[0], v[1], v[2]);
    for (i, c) in last.poses[0].contacts.iter().enumerate() {
        let row = format!(
            "<tr><td>{i}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>",
            c.finger,
            c.link,
            c.kind,
            f4(&c.p_w)
        );
        assert!(dom.contains(&row), "contact row {row}");
    }
    assert!(!dom.contains(&format!(
        "<tr><td>{}</td><td>",
        last.poses[0].contacts.len()
    )));
    // Without WebGL the page draws nothing in the view: the check fails.
    let (o, f, r) = count_colours(&read_png(&blank), nf);
    assert!(
        !shows_object_and_hand(o, &f, r),
        "without WebGL the check must fail: object {o} px, fingers {f:?} px of {r}"
    );
    std::fs::remove_dir_all(&out).ok();
}
