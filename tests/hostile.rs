//! Hostile input against the real binary and the library: files that
//! cannot be read, outputs that cannot be written, text at and past the
//! nesting limit, byte-order marks and CR line ends, imports that reach a
//! file twice, loads that overflow, and a study's output under different
//! thread counts. Each case failed (crash, wrong exit code, silent loss or
//! a different answer) before the change that made it pass.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

const WORKED: &str = "examples/worked_beam.pelv";

mod common;
use common::bin::{root, run, Out, Scratch};

fn pelv_with(args: &[&str], stdout: Option<std::fs::File>) -> Out {
    let mut a = vec!["--color", "never"];
    a.extend_from_slice(args);
    run(&a, stdout)
}

fn pelv(args: &[&str]) -> Out {
    pelv_with(args, None)
}

/// A scratch folder for one test of this file.
fn scratch(tag: &str) -> Scratch {
    Scratch::new("hostile", tag)
}

fn worked() -> String {
    std::fs::read_to_string(root().join(WORKED)).unwrap()
}

fn codes(stderr: &str) -> Vec<String> {
    let mut v: Vec<String> = stderr
        .match_indices("E0")
        .chain(stderr.match_indices("W0"))
        .filter_map(|(i, _)| stderr.get(i..i + 5))
        .filter(|c| c[1..].chars().all(|d| d.is_ascii_digit()))
        .map(String::from)
        .collect();
    v.sort();
    v
}

#[test]
fn a_command_line_file_that_cannot_be_read_is_e0103_and_exit_2() {
    let s = scratch("unreadable");
    let dir = s.0.to_str().unwrap().to_string();
    let bad_utf8 = s.bytes("bad.pelv", b"param x = 1 \xff\n");
    let utf16 = s.bytes("u16.pelv", b"\xff\xfep\x00a\x00r\x00");
    for (what, path) in [
        ("a directory", dir.as_str()),
        ("invalid UTF-8", bad_utf8.as_str()),
        ("UTF-16", utf16.as_str()),
        ("a device", "/dev/zero"),
        ("random bytes without end", "/dev/urandom"),
    ] {
        for cmd in ["check", "solve", "fmt"] {
            let o = pelv(&[cmd, path]);
            assert_eq!(o.code, 2, "{cmd} {what}: {}", o.stderr);
            assert!(o.stderr.contains("E0103"), "{cmd} {what}: {}", o.stderr);
            assert!(
                o.stderr.contains("cannot read"),
                "{cmd} {what}: {}",
                o.stderr
            );
        }
    }
}

#[test]
fn an_import_of_a_device_is_refused_before_it_is_read() {
    let s = scratch("import-device");
    let m = s.file("m.pelv", "import \"/dev/zero\"\nimport \"/dev/urandom\"\n");
    let o = pelv(&["check", &m]);
    // An import that cannot be read is a model error (exit 1), with its place.
    assert_eq!(o.code, 1, "{}", o.stderr);
    assert_eq!(codes(&o.stderr), ["E0103", "E0103"], "{}", o.stderr);
    assert!(o.stderr.contains("not a regular file"), "{}", o.stderr);
    assert!(o.stderr.contains("m.pelv:1:8"), "{}", o.stderr);
}

#[test]
fn a_file_above_the_size_limit_is_refused() {
    let s = scratch("big");
    // 16 MiB and one byte of blanks: refused from its size alone.
    let big = s.bytes("big.pelv", &vec![b' '; (16 << 20) + 1]);
    let o = pelv(&["check", &big]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("more than the limit of 16 MiB"),
        "{}",
        o.stderr
    );
}

#[test]
fn output_that_cannot_be_written_is_an_error() {
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        return; // not Linux
    };
    for args in [
        vec!["solve", WORKED],
        vec!["solve", WORKED, "--format", "json"],
        vec!["compile", WORKED, "--emit", "mps"],
        vec![
            "run",
            "examples/analytic_rotated_beam.pelv",
            "--study",
            "flexion",
        ],
        vec!["render", WORKED],
    ] {
        let o = pelv_with(&args, Some(full.try_clone().unwrap()));
        assert_eq!(o.code, 2, "{args:?}: {}", o.stderr);
        assert!(
            o.stderr.contains("cannot write to stdout"),
            "{args:?}: {}",
            o.stderr
        );
    }
}

#[test]
fn output_naming_the_model_is_refused_and_the_model_kept() {
    let s = scratch("overwrite");
    let text = std::fs::read_to_string(root().join("examples/analytic_rotated_beam.pelv")).unwrap();
    let m = s.file("m.pelv", &text);
    for args in [
        vec!["run", m.as_str(), "--study", "flexion", "-o", m.as_str()],
        vec![
            "run",
            m.as_str(),
            "--study",
            "flexion",
            "--plot",
            m.as_str(),
        ],
        vec!["render", m.as_str(), "-o", m.as_str()],
    ] {
        let o = pelv(&args);
        assert_eq!(o.code, 2, "{args:?}: {}", o.stderr);
        assert!(o.stderr.contains("would be overwritten"), "{}", o.stderr);
        assert_eq!(std::fs::read_to_string(&m).unwrap(), text, "{args:?}");
    }
    // The same file by another spelling is refused too.
    let other = format!("{}/./m.pelv", s.0.display());
    let o = pelv(&["render", &m, "-o", &other]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert_eq!(std::fs::read_to_string(&m).unwrap(), text);
}

#[test]
fn a_byte_order_mark_is_skipped_and_cr_ends_a_line() {
    let s = scratch("bom-cr");
    let w = worked();
    let mut bom = b"\xef\xbb\xbf".to_vec();
    bom.extend_from_slice(w.as_bytes());
    let bom = s.bytes("bom.pelv", &bom);
    let cr = s.file("cr.pelv", &w.replace('\n', "\r"));
    let crlf = s.file("crlf.pelv", &w.replace('\n', "\r\n"));
    for f in [&bom, &cr, &crlf] {
        let o = pelv(&["check", f]);
        assert_eq!(o.code, 0, "{f}: {}", o.stderr);
        // The comments end at their line end: every item is seen.
        assert!(
            o.stderr
                .contains("ok: 2 muscles, 0 ligaments, 1 joints, 1 free bodies, 2 stages"),
            "{f}: {}",
            o.stderr
        );
    }
    // `fmt` keeps the mark and formats what follows; a CR-only file
    // formats to a fixed point that still means the same.
    let o = pelv(&["fmt", &bom]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let formatted = std::fs::read(&bom).unwrap();
    assert!(formatted.starts_with(b"\xef\xbb\xbf"), "the mark is kept");
    assert_eq!(pelv(&["fmt", "--check", &bom]).code, 0);
    assert_eq!(pelv(&["fmt", &cr]).code, 0);
    assert_eq!(pelv(&["fmt", "--check", &cr]).code, 0);
    let o = pelv(&["check", &cr]);
    assert!(o.stderr.contains("ok: 2 muscles"), "{}", o.stderr);
    // A syntax error after CR-only lines is placed on its line.
    let broken = s.file(
        "broken.pelv",
        "// a comment\rlink beam {\r  orign (0, 0, 0) m\r}\r",
    );
    let o = pelv(&["check", &broken]);
    assert_eq!(o.code, 1, "{}", o.stderr);
    assert!(o.stderr.contains("found `orign`"), "{}", o.stderr);
}

/// Text at the limit works; one level more is E0002 with its place, and
/// far more (the depths that crashed the resolver) the same, at once.
#[test]
fn nesting_at_the_limit_works_and_past_it_is_e0002() {
    let s = scratch("deep");
    let max = pelv::syntax::parser::MAX_DEPTH;
    let stage = "\nlink beam { origin (0, 0, 0) m }\n";
    type Make = Box<dyn Fn(usize) -> String>;
    let cases: Vec<(&str, Make)> = vec![
        (
            "parentheses",
            Box::new(|n| format!("{}1{}", "(".repeat(n - 1), ")".repeat(n - 1))),
        ),
        (
            "unary minus",
            Box::new(|n| format!("{}1", "-".repeat(n - 1))),
        ),
        (
            "calls",
            Box::new(|n| format!("{}1{}", "abs(".repeat(n - 1), ")".repeat(n - 1))),
        ),
        ("a flat sum", Box::new(|n| vec!["1"; n].join(" + "))),
        ("powers", Box::new(|n| vec!["1"; n].join("^"))),
    ];
    // Alone, and after 2,500 other items: a text that long is parsed in
    // pieces on several threads (syntax::parser::parse_pool), whose
    // stacks must hold the limit too (an unoptimised build's did not).
    for pad in [0usize, 2_500] {
        let before: String = (0..pad).map(|i| format!("const pad{i} = {i}\n")).collect();
        let line = pad + 1;
        for (what, make) in &cases {
            let ok = s.file(
                "ok.pelv",
                &format!("{before}const x = {}{stage}", make(max)),
            );
            let o = pelv(&["check", &ok]);
            assert_eq!(o.code, 0, "{what} at the limit after {pad}: {}", o.stderr);
            for n in [max + 1, 11_000] {
                let text = format!("{before}const x = {}{stage}", make(n));
                let deep = s.file("deep.pelv", &text);
                let o = pelv(&["check", &deep]);
                assert_eq!(o.code, 1, "{what} of {n} after {pad}: {}", o.stderr);
                assert_eq!(codes(&o.stderr), ["E0002"], "{what} of {n}: {}", o.stderr);
                let at = format!("deep.pelv:{line}:");
                assert!(o.stderr.contains(&at), "{what} after {pad}: {}", o.stderr);
            }
        }
    }
}

#[test]
fn a_file_imported_by_two_spellings_is_read_once() {
    let s = scratch("self-import");
    let w = worked();
    let abs = s.0.join("m.pelv");
    let m = s.file("m.pelv", &format!("import \"{}\"\n{w}", abs.display()));
    let o = pelv(&["check", &m]);
    assert_eq!(o.code, 1, "{}", o.stderr);
    assert_eq!(
        codes(&o.stderr),
        ["E0104"],
        "one cycle, no E0102: {}",
        o.stderr
    );
    #[cfg(unix)]
    {
        // A folder linked to itself: one cycle, not 280 duplicates.
        std::os::unix::fs::symlink(".", s.0.join("loop")).unwrap();
        let l = s.file("l.pelv", &format!("import \"loop/l.pelv\"\n{w}"));
        let o = pelv(&["check", &l]);
        assert_eq!(o.code, 1, "{}", o.stderr);
        assert_eq!(codes(&o.stderr), ["E0104"], "{}", o.stderr);
        // Diamond imports through the link are one file too.
        s.file("part.pelv", "param unused_here = 1\n");
        let d = s.file(
            "d.pelv",
            &format!("import \"part.pelv\"\nimport \"loop/part.pelv\"\n{w}"),
        );
        let o = pelv(&["check", &d]);
        assert_eq!(o.code, 0, "{}", o.stderr);
    }
}

#[test]
fn an_objective_that_overflows_is_never_a_success() {
    let s = scratch("overflow");
    let w = worked();
    assert!(w.contains("force (0, -100, 0) N"));
    let m = s.file(
        "m.pelv",
        &w.replace("force (0, -100, 0) N", "force (0, -1e150, 0) N"),
    );
    for format in ["table", "json", "csv"] {
        let o = pelv(&["solve", &m, "--format", format]);
        assert_eq!(o.code, 3, "{format}: {}", o.stderr);
        assert!(o.stdout.is_empty(), "{format}: {}", o.stdout);
        assert_eq!(codes(&o.stderr), ["E0503"], "{}", o.stderr);
        assert!(o.stderr.contains("no finite optimum"), "{}", o.stderr);
    }
}

#[test]
fn a_model_without_a_stage_is_not_solved() {
    let s = scratch("stageless");
    let w = worked();
    let cut = w.find("stage ").unwrap();
    let m = s.file("m.pelv", &w[..cut]);
    assert_eq!(pelv(&["check", &m]).code, 0);
    for cmd in ["solve", "compile"] {
        let o = pelv(&[cmd, &m]);
        assert_eq!(o.code, 2, "{cmd}: {}", o.stderr);
        assert_eq!(codes(&o.stderr), ["E0404"], "{}", o.stderr);
        assert!(o.stdout.is_empty());
    }
    let o = pelv(&["render", &m, "--solve"]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    // Drawing without solving needs no stage.
    assert_eq!(pelv(&["render", &m]).code, 0);
}

#[test]
fn help_describes_every_option_and_max_iter_is_only_where_it_acts() {
    for cmd in ["check", "compile", "solve", "run", "render", "fmt"] {
        let o = pelv(&[cmd, "--help"]);
        assert_eq!(o.code, 0);
        // clap prints an option's description after it on its line, or
        // (long help) on the lines below it, indented further.
        let lines: Vec<&str> = o.stdout.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            let t = line.trim_start();
            // (`- stress: ...` lines list an option's values.)
            if (t.starts_with('-') && !t.starts_with("- ")) || t.starts_with('<') {
                let indent = line.len() - t.len();
                let below = lines.get(i + 1).is_some_and(|n| {
                    let nt = n.trim_start();
                    !nt.is_empty() && n.len() - nt.len() > indent
                });
                let described = t.trim_end().contains("  ") || below;
                assert!(described, "`pelv {cmd} --help`: `{t}` has no description");
            }
        }
        let has = o.stdout.contains("--max-iter");
        assert_eq!(
            has,
            matches!(cmd, "compile" | "solve" | "run" | "render"),
            "`pelv {cmd} --help`:\n{}",
            o.stdout
        );
    }
}

#[test]
fn a_failed_posture_in_json_says_where_it_failed() {
    let s = scratch("json-failure");
    let text = "param flexion = 0 deg\n\
        link beam { rotate z by flexion }\n\
        joint hinge between ground and beam at beam (0, 0, 0) m\n\
        muscle m1 { path ground (0.05, 0.2, 0) m -> beam (0.05, 0, 0) m  pcsa 100 mm2 }\n\
        load weight { on beam at beam (0.3, 0, 0) m  force (0, -100, 0) N }\n\
        bound m1 <= 700 N\n\
        stage s { minimize max(stress(muscles)) }\n\
        study sw { sweep flexion in [0 deg, 60 deg] }\n";
    let m = s.file("m.pelv", text);
    let o = pelv(&["run", &m, "--study", "sw", "--format", "json"]);
    assert_eq!(o.code, 3, "{}", o.stderr);
    let v: serde_json::Value = serde_json::from_str(&o.stdout).unwrap();
    let failed: Vec<&serde_json::Value> = v["postures"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p.get("error").is_some())
        .collect();
    assert!(!failed.is_empty(), "{}", o.stdout);
    for p in failed {
        let f = p["params"]["flexion"].as_f64().unwrap();
        assert!(f == 0.0 || (f - 60f64.to_radians()).abs() < 1e-12, "{p}");
    }
}

/// The CSV of a study is the same bytes for any number of threads (and
/// chunks do not move with it).
#[test]
fn a_study_does_not_depend_on_the_thread_count() {
    let c = pelv::compile_str(
        "grid.pelv",
        "param flexion = 0 deg\nparam load = 100 N\n\
         link beam { rotate z by flexion }\n\
         joint hinge between ground and beam at beam (0, 0, 0) m\n\
         muscle m1 { path ground (0.05, 0.2, 0) m -> beam (0.05, 0, 0) m  pcsa 100 mm2 }\n\
         muscle m2 { path ground (0.10, 0.2, 0.02) m -> beam (0.10, 0, 0) m  pcsa 150 mm2 }\n\
         muscle m3 { path ground (0.02, 0.25, -0.02) m -> beam (0.15, 0, 0) m  pcsa 80 mm2 }\n\
         load weight { on beam at beam (0.3, 0, 0) m  force (0, -load, 0) }\n\
         stage e { minimize sum(stress(muscles)^2) }\n\
         study grid { sweep flexion from 0 deg to 40 deg step 1 deg\n\
                      sweep load in [50 N, 100 N, 150 N] }\n",
    );
    assert!(!c.has_errors(), "{:?}", c.diags);
    let lay = c.layout.as_ref().unwrap();
    let study = c.model.study_by_name("grid").unwrap();
    let swept: Vec<_> = study.sweeps.iter().map(|s| s.param).collect();
    let csv = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let run = pool.install(|| pelv::study::run_study(&c.model, lay, study, &[], true, &|| {}));
        let rows: Vec<Result<pelv::solve::Solution, String>> = run
            .solutions
            .into_iter()
            .map(|r| r.map_err(|f| format!("{:?}", f.diags)))
            .collect();
        (
            pelv::report::study_csv(&c.model, &swept, &rows),
            run.rebuilds,
        )
    };
    let (one, rebuilds) = csv(1);
    assert_eq!(one.lines().count(), 1 + 41 * 3);
    for threads in [2, 3, 7] {
        let (other, r) = csv(threads);
        assert_eq!(other, one, "{threads} threads");
        assert_eq!(r, rebuilds, "the same chunks with {threads} threads");
    }
}

/// The "did you mean" search grows linearly with the length of the names
/// and with their number: the work counted for twice the size is about
/// twice the work (it was the square: 20k-character names took 0.8 s,
/// 100k more than 20 s).
#[test]
fn the_suggestion_search_grows_linearly() {
    use pelv::names::suggest_counted;
    let work_for_length = |n: usize| {
        let right = "a".repeat(n);
        let typo = format!("{}b", "a".repeat(n - 1));
        let (s, w) = suggest_counted(&typo, [right.as_str()].into_iter());
        assert_eq!(s.as_deref(), Some(right.as_str()));
        w
    };
    let (w1, w2) = (work_for_length(10_000), work_for_length(20_000));
    let r = w2 as f64 / w1 as f64;
    assert!((1.9..2.1).contains(&r), "length: {w1} then {w2} steps");
    let work_for_count = |n: usize| {
        let names: Vec<String> = (0..n).map(|i| format!("link_{i:06}")).collect();
        let (_, w) = suggest_counted("lnik_000042", names.iter().map(String::as_str));
        w
    };
    let (w1, w2) = (work_for_count(2_000), work_for_count(4_000));
    let r = w2 as f64 / w1 as f64;
    assert!((1.8..2.2).contains(&r), "count: {w1} then {w2} steps");
}

/// Chains that the resolver and the kinematics walked recursively (and
/// so overflowed the stack) are walked with explicit stacks now: on a
/// thread with 512 KiB of stack, a chain of 10,000 consts, a cycle of
/// 10,000 consts and a parent chain of 10,000 links written child first
/// all compile. Before, each needed one stack frame per link of the chain.
#[test]
fn long_chains_need_no_deep_stack() {
    let n = 10_000;
    let chain = format!(
        "param p = 1 mm\n{}const c{n} = p\nlink a {{ origin (c0, 0, 0) }}\n",
        (0..n)
            .map(|i| format!("const c{i} = c{} + 1 mm\n", i + 1))
            .collect::<String>()
    );
    let cycle: String = (0..n)
        .map(|i| format!("const c{i} = c{} + 1\n", (i + 1) % n))
        .collect();
    let links = format!(
        "{}link l{} {{ origin (0, 0, 0) m }}\n",
        (0..n - 1)
            .map(|i| format!("link l{i} {{ parent l{} origin (1, 0, 0) mm }}\n", i + 1))
            .collect::<String>(),
        n - 1
    );
    let run = move || {
        let c = pelv::compile_str("chain.pelv", &chain);
        assert!(!c.has_errors(), "{:?}", c.diags.first());
        let c = pelv::compile_str("cycle.pelv", &cycle);
        let codes: Vec<&str> = c.diags.iter().map(|d| d.code).collect();
        assert_eq!(codes, ["E0107"]);
        let c = pelv::compile_str("links.pelv", &links);
        assert!(!c.has_errors(), "{:?}", c.diags.first());
        let env = pelv::eval::env_for(&c.model, &[], &mut Vec::new());
        let geo = pelv::kinematics::poses(&c.model, &env, &mut Vec::new());
        let l0 = c
            .model
            .links
            .iter()
            .find(|(_, l)| l.name == "l0")
            .unwrap()
            .0;
        // Each link sits 1 mm along its parent's x.
        assert!((geo.pose(l0).p.x - (n - 1) as f64 * 1e-3).abs() < 1e-9);
    };
    std::thread::Builder::new()
        .stack_size(512 << 10)
        .spawn(run)
        .unwrap()
        .join()
        .unwrap();
}
