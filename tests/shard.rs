//! `pelv run --shard K/N` and `pelv merge` against the plain run, for every
//! format that can be sharded: the merged output is the unsharded output,
//! byte for byte (JSON but for its wall-clock `solve_time_s`), for several
//! N including more shards than the study has chunks; a Parquet file reads
//! back to the CSV's numbers; shards that do not fit are E0904.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

mod common;
use common::bin::{run, Scratch};

/// 121 x 3 = 363 postures: three chunks of `study::CHUNK` (128), the last one short.
const MODEL: &str = "\
param flexion = 0 deg
param extra = 0 N
link beam { rotate z by flexion }
joint hinge between ground and beam at beam (0, 0, 0) m
muscle m1 { path ground (0.05, 0.2, 0) m -> beam (0.05, 0, 0) m  pcsa 100 mm2 }
muscle m2 { path ground (0.10, 0.2, 0) m -> beam (0.10, 0, 0) m  pcsa 100 mm2 }
load weight { on beam at beam (0.3, 0, 0) m  force (0 N, -100 N - extra, 0 N) }
stage s { minimize sum(stress(muscles)^2) }
study grid {
  sweep flexion from 0 deg to 60 deg step 0.5 deg
  sweep extra in [0 N, 25 N, 50 N]
}
study small { sweep flexion in [0 deg, 10 deg] }
";

fn pelv(args: &[&str]) -> String {
    let mut a = vec!["--color", "never"];
    a.extend_from_slice(args);
    let o = run(&a, None);
    assert_eq!(o.code, 0, "pelv {args:?}: {}", o.stderr);
    o.stdout
}

fn pelv_err(args: &[&str]) -> (i32, String) {
    let mut a = vec!["--color", "never"];
    a.extend_from_slice(args);
    let o = run(&a, None);
    (o.code, o.stderr)
}

/// The JSON text with every `"solve_time_s": ...` value replaced by 0.
fn mask_times(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("\"solve_time_s\": ") {
            Some(i) => {
                let end = if l.ends_with(',') { "," } else { "" };
                format!("{}\"solve_time_s\": 0{end}", &l[..i])
            }
            None => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn shards_and_merge(s: &Scratch, model: &str, format: &str, n: usize) -> Vec<u8> {
    let mut parts = Vec::new();
    // Given to merge last first: the order of the files does not matter.
    for k in (1..=n).rev() {
        let out = s.path(&format!("part{k}of{n}.{format}"));
        let out = out.to_str().unwrap().to_string();
        let shard = format!("{k}/{n}");
        pelv(&[
            "run", model, "--study", "grid", "--format", format, "--shard", &shard, "-o", &out,
        ]);
        parts.push(out);
    }
    let merged = s.path(&format!("merged{n}.{format}"));
    let merged = merged.to_str().unwrap().to_string();
    let mut args = vec!["merge"];
    args.extend(parts.iter().map(String::as_str));
    args.extend(["-o", merged.as_str()]);
    pelv(&args);
    std::fs::read(&merged).unwrap()
}

#[test]
fn merged_shards_are_the_unsharded_output_in_every_format() {
    let s = Scratch::new("shard", "formats");
    let model = s.file("m.pelv", MODEL);
    for format in ["csv", "json", "parquet"] {
        let whole = s.path(&format!("whole.{format}"));
        let whole_s = whole.to_str().unwrap();
        pelv(&[
            "run", &model, "--study", "grid", "--format", format, "-o", whole_s,
        ]);
        let whole = std::fs::read(&whole).unwrap();
        // 363 postures are 3 chunks: 2 shards split them unevenly, 4 and 9
        // leave some empty.
        for n in [1, 2, 3, 4, 9] {
            let merged = shards_and_merge(&s, &model, format, n);
            if format == "json" {
                let (a, b) = (
                    String::from_utf8(whole.clone()).unwrap(),
                    String::from_utf8(merged).unwrap(),
                );
                assert_eq!(mask_times(&a), mask_times(&b), "{format}, {n} shards");
            } else {
                assert!(whole == merged, "{format}, {n} shards: the bytes differ");
            }
        }
    }
}

#[test]
fn a_shard_is_whole_chunks_of_the_run() {
    let s = Scratch::new("shard", "slice");
    let model = s.file("m.pelv", MODEL);
    let whole = pelv(&["run", &model, "--study", "grid"]);
    let part = pelv(&["run", &model, "--study", "grid", "--shard", "2/3"]);
    // 3 chunks over 3 shards: one each; shard 2 is the second chunk.
    let c = pelv::study::CHUNK;
    assert!(
        2 * c < 363 && 363 <= 3 * c,
        "the grid is no longer 3 chunks"
    );
    let mut lines = part.lines();
    assert_eq!(
        lines.next().unwrap(),
        format!(
            "# pelv shard 2/3 of study grid of model m: postures {}-{} of 363",
            c + 1,
            2 * c
        )
    );
    let rows: Vec<&str> = lines.collect();
    let all: Vec<&str> = whole.lines().collect();
    assert_eq!(rows[0], all[0]);
    assert_eq!(&rows[1..], &all[c + 1..2 * c + 1]);
}

#[test]
fn parquet_reads_back_to_the_csv_numbers() {
    let s = Scratch::new("shard", "parquet");
    let model = s.file("m.pelv", MODEL);
    let out = s.path("g.parquet");
    pelv(&[
        "run",
        &model,
        "--study",
        "grid",
        "--format",
        "parquet",
        "-o",
        out.to_str().unwrap(),
    ]);
    let csv = pelv(&["run", &model, "--study", "grid"]);
    let t = pelv::parquet_out::read(std::fs::read(&out).unwrap()).unwrap();
    let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let mut fields = t.names.clone();
    fields.push("status".into());
    assert_eq!(fields, head);
    assert_eq!(t.rows(), 363);
    for (c, name) in head.iter().enumerate().filter(|(_, h)| **h != "status") {
        let col = t.column(name).unwrap();
        for (r, line) in csv.lines().skip(1).enumerate() {
            let cell: f64 = line.split(',').nth(c).unwrap().parse().unwrap();
            assert_eq!(col[r], Some(cell), "{name} row {r}");
        }
    }
    assert!(t.status.iter().all(|s| s == "solved"));
    assert!(t.meta.contains(&("pelv.study".into(), "grid".into())));
}

#[test]
fn shards_that_do_not_fit_are_e0904() {
    let s = Scratch::new("shard", "misfit");
    let model = s.file("m.pelv", MODEL);
    let part = |study: &str, k: usize, n: usize| {
        let out = s
            .path(&format!("{study}{k}of{n}.csv"))
            .to_str()
            .unwrap()
            .to_string();
        pelv(&[
            "run",
            &model,
            "--study",
            study,
            "--shard",
            &format!("{k}/{n}"),
            "-o",
            &out,
        ]);
        out
    };
    let (a, c) = (part("grid", 1, 3), part("grid", 3, 3));
    let (code, err) = pelv_err(&["merge", &a, &c]);
    assert_eq!(code, 2);
    assert!(
        err.contains("E0904") && err.contains("shard 2/3 is missing"),
        "{err}"
    );
    let b = part("grid", 2, 3);
    let (code, err) = pelv_err(&["merge", &a, &b, &b, &c]);
    assert_eq!(code, 2);
    assert!(
        err.contains("E0904") && err.contains("given twice"),
        "{err}"
    );
    let other = part("small", 2, 3);
    let (code, err) = pelv_err(&["merge", &a, &other, &c]);
    assert_eq!(code, 2);
    assert!(
        err.contains("E0904") && err.contains("another run"),
        "{err}"
    );
    // A plain run's CSV is not a shard.
    let plain = s.file("plain.csv", &pelv(&["run", &model, "--study", "grid"]));
    let (code, err) = pelv_err(&["merge", &plain]);
    assert_eq!(code, 2);
    assert!(err.contains("E0903"), "{err}");
}
