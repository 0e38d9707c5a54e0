//! `choreo rank graph` on the reference networks of issue 8.

mod common;
use common::{choreo, ok_json};

fn toy_csv() -> String {
    let lists: [(u32, &[u32]); 5] = [
        (1, &[2, 3, 6, 7, 8, 9]),
        (2, &[1, 3, 10, 11, 12]),
        (3, &[1, 2, 15, 16, 17]),
        (4, &[11, 13, 14]),
        (5, &[17, 18, 19, 20]),
    ];
    let mut s = String::from("source,target\n");
    for (a, bs) in lists {
        for b in bs {
            if a < *b || *b > 5 {
                s.push_str(&format!("{a},{b}\n"));
            }
        }
    }
    s
}

#[test]
fn divrank_and_pagerank_on_reference_graphs() {
    let dir = tempfile::tempdir().unwrap();
    let toy = dir.path().join("toy.csv");
    std::fs::write(&toy, toy_csv()).unwrap();
    let toy = toy.to_str().unwrap();
    let v = ok_json(&[
        "rank", "graph", "--edges", toy, "--method", "divrank", "--json",
    ]);
    let s = v["scores"].as_array().unwrap();
    assert_eq!(s.len(), 20);
    let top: Vec<&str> = s[..3].iter().map(|x| x["id"].as_str().unwrap()).collect();
    assert_eq!(top, ["1", "5", "4"]);
    assert!((s[0]["score"].as_f64().unwrap() - 0.362684).abs() < 1e-5);
    let v = ok_json(&[
        "rank", "graph", "--edges", toy, "--method", "pagerank", "--json",
    ]);
    let top: Vec<&str> = v["scores"].as_array().unwrap()[..3]
        .iter()
        .map(|x| x["id"].as_str().unwrap())
        .collect();
    assert_eq!(top, ["1", "2", "3"]);

    // Langville–Meyer, directed, weighted column, α = 0.9.
    let lm = dir.path().join("lm.csv");
    let rows = "1,2,1\n1,3,1\n3,1,1\n3,2,1\n3,5,1\n4,5,1\n4,6,1\n5,4,1\n5,6,1\n6,4,1\n";
    std::fs::write(&lm, rows).unwrap();
    let v = ok_json(&[
        "rank",
        "graph",
        "--edges",
        lm.to_str().unwrap(),
        "--weighted",
        "--directed",
        "--method",
        "pagerank",
        "--damping",
        "0.9",
        "--json",
    ]);
    let first = &v["scores"][0];
    assert_eq!(first["id"], "4");
    assert!((first["score"].as_f64().unwrap() - 0.37508082).abs() < 1e-7);
}

#[test]
fn bad_rows_name_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.csv");
    std::fs::write(&p, "a,b,1\nb,c,1\nc,d,heavy\n").unwrap();
    let out = choreo(&[
        "rank",
        "graph",
        "--edges",
        p.to_str().unwrap(),
        "--weighted",
        "--json",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.csv") && err.contains("line 3") && err.contains("heavy"),
        "{err}"
    );
}
