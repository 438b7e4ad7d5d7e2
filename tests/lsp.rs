//! Starts the real `pelv lsp` binary and speaks JSON-RPC over its stdin and
//! stdout: initialize, didOpen of a file with an error, publishDiagnostics
//! with the code and range, didChange that fixes it, hover, definition,
//! references, document symbols, completion, formatting, shutdown, exit.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use serde_json::{json, Value};

mod common;
use common::lsp::Client;

/// A request that must succeed: its `result`.
trait Request {
    fn request(&mut self, method: &str, params: Value) -> Value;
}

impl Request for Client {
    fn request(&mut self, method: &str, params: Value) -> Value {
        let m = self.call(method, params);
        assert!(m.get("error").is_none(), "{method} failed: {m}");
        m["result"].clone()
    }
}

const BROKEN: &str = "link beam { origin (0, 0, 0) m }
joint hinge between ground and beem at beam (0, 0, 0) m
muscle m1 { path ground (0.05, 0.2, 0) m -> beam (0.05, 0, 0) m  pcsa 100 mm2 }
muscle m2 { path ground (0.10, 0.2, 0) m -> beam (0.10, 0, 0) m  pcsa 100 mm2 }
load weight { on beam at beam (0.3, 0, 0) m  force (0, -100, 0) N }
stage endurance { minimize max(stress(muscles)) }
";

#[test]
fn lsp_session() {
    let dir = std::env::temp_dir().join(format!("pelv-lsp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("model.pelv");
    std::fs::write(&path, BROKEN).unwrap();
    let uri = format!("file://{}", path.display());

    let mut c = Client::spawn();
    let init = c.request(
        "initialize",
        json!({"processId": null, "rootUri": null, "capabilities": {}}),
    );
    let caps = &init["capabilities"];
    assert_eq!(caps["hoverProvider"], json!(true));
    assert_eq!(caps["definitionProvider"], json!(true));
    c.notify("initialized", json!({}));

    // An error: the unknown link `beem` on line 1 (0-based), columns 31..35.
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": uri, "languageId": "pelv", "version": 1, "text": BROKEN}}),
    );
    let d = c.diagnostics_for(&uri);
    let errs: Vec<&Value> = d.iter().filter(|x| x["severity"] == 1).collect();
    assert_eq!(errs.len(), 1, "{d:?}");
    assert_eq!(errs[0]["code"], "E0101");
    assert_eq!(
        errs[0]["range"],
        json!({"start": {"line": 1, "character": 31}, "end": {"line": 1, "character": 35}})
    );
    assert!(errs[0]["message"]
        .as_str()
        .unwrap()
        .contains("did you mean `beam`"));

    // The fix clears the error.
    let fixed = BROKEN.replace("beem", "beam");
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 2}, "contentChanges": [{"text": fixed}]}),
    );
    let d = c.diagnostics_for(&uri);
    assert!(d.iter().all(|x| x["severity"] != 1), "{d:?}");

    // Hover on `m1` (line 2, column 8): a muscle with its pcsa and length.
    let h = c.request(
        "textDocument/hover",
        json!({"textDocument": {"uri": uri}, "position": {"line": 2, "character": 8}}),
    );
    let text = h["contents"]["value"].as_str().unwrap();
    assert!(text.contains("muscle `m1`"), "{text}");
    assert!(text.contains("pcsa 100 mm2"), "{text}");
    // The path is 0.2 m long: 200 mm.
    assert!(text.contains("path length 200 mm"), "{text}");

    // Definition of `beam` used in the joint (line 1, column 33) is the
    // link's name on line 0, columns 5..9.
    let def = c.request(
        "textDocument/definition",
        json!({"textDocument": {"uri": uri}, "position": {"line": 1, "character": 33}}),
    );
    assert_eq!(def["uri"], uri);
    assert_eq!(
        def["range"],
        json!({"start": {"line": 0, "character": 5}, "end": {"line": 0, "character": 9}})
    );

    // References of `beam`: the definition, the joint (twice), both paths,
    // the load (twice).
    let refs = c.request(
        "textDocument/references",
        json!({"textDocument": {"uri": uri}, "position": {"line": 0, "character": 6},
               "context": {"includeDeclaration": true}}),
    );
    assert_eq!(refs.as_array().unwrap().len(), 7, "{refs}");

    let syms = c.request(
        "textDocument/documentSymbol",
        json!({"textDocument": {"uri": uri}}),
    );
    let names: Vec<&str> = syms
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    for n in ["beam", "hinge", "m1", "m2", "weight", "endurance"] {
        assert!(names.contains(&n), "{n} missing from {names:?}");
    }

    let comp = c.request(
        "textDocument/completion",
        json!({"textDocument": {"uri": uri}, "position": {"line": 5, "character": 0}}),
    );
    let labels: Vec<&str> = comp
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["label"].as_str().unwrap())
        .collect();
    // Keywords come from the grammar (activation and fmax were missing from
    // a hand-kept list), functions and selectors from their own lists.
    for n in [
        "muscle",
        "activation",
        "fmax",
        "sin",
        "ground",
        "N*m",
        "m1",
        "beam",
        "endurance",
    ] {
        assert!(labels.contains(&n), "{n} missing from completion");
    }

    let edits = c.request(
        "textDocument/formatting",
        json!({"textDocument": {"uri": uri}, "options": {"tabSize": 2, "insertSpaces": true}}),
    );
    let edits = edits.as_array().unwrap();
    assert_eq!(edits.len(), 1);
    assert!(edits[0]["newText"]
        .as_str()
        .unwrap()
        .starts_with("link beam {\n  origin (0, 0, 0) m\n}\n"));

    // Half-typed text must not crash the server.
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 3}, "contentChanges": [{"text": "muscle x { path a. -> "}]}),
    );
    let d = c.diagnostics_for(&uri);
    assert_eq!(d[0]["code"], "E0001");
    let h = c.request(
        "textDocument/hover",
        json!({"textDocument": {"uri": uri}, "position": {"line": 0, "character": 99}}),
    );
    assert!(h.is_null());

    let r = c.request("shutdown", Value::Null);
    assert!(r.is_null());
    c.notify("exit", Value::Null);
    let status = c.child.wait().unwrap();
    assert!(status.success());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A model whose `test` fails shows E0603 at the expectation, and the test
/// is a document symbol.
#[test]
fn lsp_shows_a_failing_test_at_its_expectation() {
    // Under target/tmp, overwritten by the next run (not left in /tmp).
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("pelv-lsp-test");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("model.pelv");
    let text = BROKEN.replace("beem", "beam")
        + "test strong {\n  expect m1.force <= 100 N\n  expect m2.force <= 300 N\n}\n";
    std::fs::write(&path, &text).unwrap();
    let uri = format!("file://{}", path.display());
    let mut c = Client::spawn();
    c.request(
        "initialize",
        json!({"processId": null, "rootUri": null, "capabilities": {}}),
    );
    c.notify("initialized", json!({}));
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": uri, "languageId": "pelv", "version": 1, "text": text}}),
    );
    let d = c.diagnostics_for(&uri);
    let errs: Vec<&Value> = d.iter().filter(|x| x["severity"] == 1).collect();
    assert_eq!(errs.len(), 1, "{d:?}");
    assert_eq!(errs[0]["code"], "E0603");
    // endurance: both muscles at 200 N; the expectation is on line 7
    assert_eq!(
        errs[0]["range"]["start"],
        json!({"line": 7, "character": 2})
    );
    assert!(errs[0]["message"]
        .as_str()
        .unwrap()
        .contains("found 200 N > 100 N"));
    let syms = c.request(
        "textDocument/documentSymbol",
        json!({"textDocument": {"uri": uri}}),
    );
    assert!(syms
        .as_array()
        .unwrap()
        .iter()
        .any(|s| s["name"] == "strong"));
    c.request("shutdown", json!(null));
    c.notify("exit", json!(null));
}

/// A `sweep from` reads its table from disk beside the open document: a
/// cell that is not a number is E0704 at the path, with the file's line and
/// column in the message; fixing the table on disk and editing the document
/// clears it.
#[test]
fn lsp_reads_tables_beside_the_document() {
    let dir = std::env::temp_dir().join(format!("pelv-lsp-table-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("trial.csv"), "flexion [deg]\n0\nx\n").unwrap();
    let path = dir.join("model.pelv");
    let text = "param flexion = 0 deg\n\
        link beam { rotate z by flexion }\n\
        joint hinge between ground and beam at beam (0, 0, 0) m\n\
        muscle m1 { path ground (0.05, 0.2, 0) m -> beam (0.05, 0, 0) m  pcsa 100 mm2 }\n\
        load weight { on beam at beam (0.3, 0, 0) m  force (0, -100, 0) N }\n\
        stage s { minimize max(stress(muscles)) }\n\
        study trial { sweep from \"trial.csv\" }\n";
    std::fs::write(&path, text).unwrap();
    let uri = format!("file://{}", path.display());
    let mut c = Client::spawn();
    c.request(
        "initialize",
        json!({"processId": null, "rootUri": null, "capabilities": {}}),
    );
    c.notify("initialized", json!({}));
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": uri, "languageId": "pelv", "version": 1, "text": text}}),
    );
    let d = c.diagnostics_for(&uri);
    assert_eq!(d.len(), 1, "{d:?}");
    assert_eq!(d[0]["code"], "E0704");
    assert_eq!(d[0]["range"]["start"], json!({"line": 6, "character": 25}));
    assert!(d[0]["message"]
        .as_str()
        .unwrap()
        .contains("line 3, column 1 (`flexion`)"));
    std::fs::write(dir.join("trial.csv"), "flexion [deg]\n0\n30\n").unwrap();
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 2},
               "contentChanges": [{"text": format!("{text}\n")}]}),
    );
    let d = c.diagnostics_for(&uri);
    assert!(d.is_empty(), "{d:?}");
    c.request("shutdown", json!(null));
    c.notify("exit", json!(null));
    let _ = std::fs::remove_dir_all(&dir);
}
