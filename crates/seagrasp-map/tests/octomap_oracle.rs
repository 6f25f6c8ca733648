//! OctoMap 1.9.7 itself as the oracle, through Debian's `octomap-tools` (`.ci/run` installs
//! them): the same scans go into seagrasp's map and, as a `.graph` file, into OctoMap's
//! `graph2tree`; the trees OctoMap writes (`.bt` and the full-log-odds `.ot`) are read back and
//! compared voxel by voxel. OctoMap's `convert_octree` reads seagrasp's `.bt` (it refuses a file
//! whose node count does not match its data).
//!
//! The tools missing is a loud skip on a developer machine and a failure under CI.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_map::io::{write_scan_graph, GraphScan};
use seagrasp_map::synthetic::SeabedPipeScan;
use seagrasp_map::{compare_maps, OccupancyOcTree, OccupancyParams};
use std::path::{Path, PathBuf};
use std::process::Command;

fn tool(name: &str) -> Option<PathBuf> {
    std::env::var_os("PATH")?
        .to_str()?
        .split(':')
        .map(|d| Path::new(d).join(name))
        .find(|p| p.is_file())
}

fn tools_or_skip(test: &str) -> Option<(PathBuf, PathBuf)> {
    match (tool("graph2tree"), tool("convert_octree")) {
        (Some(g), Some(c)) => Some((g, c)),
        _ => {
            let msg = format!(
                "octomap-tools (graph2tree, convert_octree) not found on PATH: the OctoMap oracle test `{test}` \
                 cannot run. Install them: apt-get install -y --no-install-recommends octomap-tools"
            );
            if std::env::var_os("CI").is_some() {
                panic!("{msg} (CI is set, so this is a failure)");
            }
            // straight to the process's stderr: the test harness captures `eprintln!`, and a
            // skip must be seen
            use std::io::Write;
            let bar = "!".repeat(80);
            let _ = writeln!(std::io::stderr(), "\n{bar}\n!!! SKIPPED: {msg}\n{bar}\n");
            None
        }
    }
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("seagrasp-map-oracle-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Several overlapping scans from different sensor positions, each its own noise seed.
fn scans(grid: usize) -> Vec<(Vec<[f32; 3]>, [f32; 3])> {
    [
        (0.0f32, 0.0f32, 1.5f64, 1u64),
        (0.35, 0.1, 1.3, 2),
        (-0.3, 0.25, 1.65, 3),
    ]
    .iter()
    .map(|&(dx, dy, h, seed)| {
        let s = SeabedPipeScan {
            grid,
            sensor_height_m: h,
            seed,
            ..Default::default()
        };
        let pts = s
            .points()
            .iter()
            .map(|p| [p[0] + dx, p[1] + dy, p[2]])
            .collect();
        let o = s.origin();
        (pts, [o[0] + dx, o[1] + dy, o[2]])
    })
    .collect()
}

struct Case {
    name: &'static str,
    res: f64,
    max_range: Option<f64>,
    params: OccupancyParams,
    grid: usize,
}

fn run_case(graph2tree: &Path, convert: &Path, c: &Case) {
    let dir = scratch(c.name);
    let scans = scans(c.grid);
    let graph = dir.join("scans.graph");
    let gs: Vec<GraphScan> = scans
        .iter()
        .map(|(p, o)| GraphScan {
            points: p,
            origin: *o,
        })
        .collect();
    write_scan_graph(&graph, &gs).unwrap();

    // OctoMap: -g = points already in the map frame, the pose translation is the ray origin
    let bt = dir.join("octomap.bt");
    let mut cmd = Command::new(graph2tree);
    cmd.arg("-i")
        .arg(&graph)
        .arg("-o")
        .arg(&bt)
        .arg("-res")
        .arg(c.res.to_string())
        .arg("-g");
    if let Some(m) = c.max_range {
        cmd.arg("-m").arg(m.to_string());
    }
    let p = &c.params;
    cmd.arg("-sensor")
        .arg(p.prob_miss.to_string())
        .arg(p.prob_hit.to_string());
    cmd.arg("-clamping")
        .arg(p.clamp_min.to_string())
        .arg(p.clamp_max.to_string());
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "graph2tree failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );

    // seagrasp
    let mut ours = OccupancyOcTree::new(c.res, *p).unwrap();
    for (pts, o) in &scans {
        ours.insert_point_cloud_f32(pts, *o, c.max_range).unwrap();
    }

    // full log-odds tree (graph2tree writes it next to the .bt as <name>.bt.ot)
    let ot_path = dir.join("octomap.bt.ot");
    let theirs = OccupancyOcTree::read_ot_file(&ot_path, *p).unwrap();
    let full = compare_maps(&ours, &theirs).unwrap();
    // maximum-likelihood tree
    let theirs_ml = OccupancyOcTree::read_bt_file(&bt, *p).unwrap();
    let ml = compare_maps(&ours, &theirs_ml).unwrap();
    let ot_identical = std::fs::read(&ot_path)
        .unwrap()
        .ends_with(&ours.to_ot_bytes()[60..]);
    eprintln!(
        "[{}] res {} m, {} scans × {} points: known voxels {} (OctoMap .ot) / {} (.bt); state agreement {:.6} / {:.6}; \
         log-odds differing in {} voxels; nodes ours {} OctoMap {}; .ot data identical: {ot_identical}",
        c.name,
        c.res,
        scans.len(),
        scans[0].0.len(),
        full.known_voxels,
        ml.known_voxels,
        full.fraction(),
        ml.fraction(),
        full.log_odds_mismatch_voxels,
        ours.num_nodes(),
        theirs.num_nodes()
    );
    assert!(full.known_voxels > 10_000, "{full:?}");
    // the criterion: ≥ 99.9 % of voxels in the same unknown / free / occupied state
    assert!(full.fraction() >= 0.999, "{full:?}");
    assert!(ml.fraction() >= 0.999, "{ml:?}");
    assert!(
        (full.log_odds_mismatch_voxels as f64) <= 0.001 * full.known_voxels as f64,
        "{full:?}"
    );
    // memory: OctoMap's memoryUsage() is 16 bytes a node plus a 64-byte child array per inner node
    let inner = theirs.num_nodes() - theirs.num_leaf_nodes();
    let octomap_bpn = (16 * theirs.num_nodes() + 64 * inner) as f64 / theirs.num_nodes() as f64;
    eprintln!(
        "[{}] bytes per node: ours {:.1}, OctoMap {:.1}",
        c.name,
        ours.bytes_per_node(),
        octomap_bpn
    );
    assert!(ours.bytes_per_node() < octomap_bpn);

    // OctoMap reads our .bt: convert_octree checks the node count and writes the tree as .ot
    let our_bt = dir.join("ours.bt");
    ours.write_bt_file(&our_bt).unwrap();
    let conv = dir.join("ours_read_by_octomap.ot");
    let out = Command::new(convert)
        .arg(&our_bt)
        .arg(&conv)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "convert_octree rejected our .bt: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let read_back = OccupancyOcTree::read_ot_file(&conv, *p).unwrap();
    let rb = compare_maps(&ours, &read_back).unwrap();
    assert_eq!(rb.agreeing_voxels, rb.known_voxels, "{rb:?}");
    let ours_ml = OccupancyOcTree::read_bt_file(&our_bt, *p).unwrap();
    assert_eq!(read_back.num_nodes(), ours_ml.num_nodes());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn same_occupancy_as_octomap_default_sensor_model() {
    let Some((g, c)) = tools_or_skip("same_occupancy_as_octomap_default_sensor_model") else {
        return;
    };
    run_case(
        &g,
        &c,
        &Case {
            name: "default",
            res: 0.02,
            max_range: None,
            params: OccupancyParams::default(),
            grid: 151,
        },
    );
}

#[test]
fn same_occupancy_as_octomap_max_range_and_custom_model() {
    let Some((g, c)) = tools_or_skip("same_occupancy_as_octomap_max_range_and_custom_model") else {
        return;
    };
    run_case(
        &g,
        &c,
        &Case {
            name: "custom",
            res: 0.05,
            max_range: Some(1.6),
            params: OccupancyParams {
                prob_hit: 0.8,
                prob_miss: 0.45,
                clamp_min: 0.2,
                clamp_max: 0.9,
                occupancy_threshold: 0.5,
            },
            grid: 201,
        },
    );
}
