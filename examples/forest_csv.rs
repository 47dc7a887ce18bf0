//! The random forest on a CSV file (`forest`): read a table with a header row, choose the target
//! columns, cross-validate, fit, look at the importances, save, load and predict.
//!
//! ```sh
//! cargo run --release --example forest_csv                          # a generated table
//! cargo run --release --example forest_csv -- pairs.csv da_1,da_2,da_3  # e.g. the demo's pairs
//! ```
//!
//! `dexmanip forest fit/predict/info` does the same from the command line.

use forest::{Dataset, Forest, ForestParams, Matrix, cross_validate, r2_score};

/// A numeric table: column names and rows.
type Table = (Vec<String>, Vec<Vec<f64>>);

/// Reads a numeric CSV with a header row.
fn read_csv(path: &str) -> Result<Table, Box<dyn std::error::Error>> {
    let mut reader = csv::Reader::from_path(path)?;
    let names = reader.headers()?.iter().map(str::to_owned).collect();
    let mut rows = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let row: Result<Vec<f64>, _> = record?.iter().map(str::parse::<f64>).collect();
        rows.push(row.map_err(|e| format!("row {}: {e}", i + 1))?);
    }
    Ok((names, rows))
}

/// A table of y1 = sin(3 x1) + x2², y2 = x1 · x3 on uniform inputs, written to `path`.
fn write_example(path: &std::path::Path) -> std::io::Result<()> {
    let mut text = String::from("x1,x2,x3,y1,y2\n");
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..2000 {
        let (a, b, c) = (uniform(), uniform(), uniform());
        let y1 = (3.0 * a).sin() + b * b;
        text.push_str(&format!("{a},{b},{c},{y1},{}\n", a * c));
    }
    std::fs::write(path, text)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    // The generated table and the saved model go to a directory of this run's own, removed at
    // the end, so that runs at the same time do not share files.
    let dir = tempfile::tempdir()?;
    let (path, targets) = match args.as_slice() {
        [path, targets] => (
            path.clone(),
            targets.split(',').map(str::to_owned).collect(),
        ),
        [] => {
            let path = dir.path().join("example.csv");
            write_example(&path)?;
            (
                path.display().to_string(),
                vec!["y1".to_owned(), "y2".to_owned()],
            )
        }
        _ => return Err("usage: forest_csv [FILE.csv TARGET1,TARGET2,…]".into()),
    };
    let (names, rows) = read_csv(&path)?;
    let target_cols: Vec<usize> = targets
        .iter()
        .map(|t| {
            names
                .iter()
                .position(|n| n == t)
                .ok_or(format!("no column {t:?}"))
        })
        .collect::<Result<_, _>>()?;
    let feature_cols: Vec<usize> = (0..names.len())
        .filter(|j| !target_cols.contains(j))
        .collect();
    let pick = |cols: &[usize]| -> Vec<f64> {
        rows.iter()
            .flat_map(|r| cols.iter().map(move |&j| r[j]))
            .collect()
    };
    let x = Matrix::new(rows.len(), feature_cols.len(), pick(&feature_cols))?;
    let y = Matrix::new(rows.len(), target_cols.len(), pick(&target_cols))?;
    let data = Dataset::new(x, y)?
        .with_feature_names(feature_cols.iter().map(|&j| names[j].clone()))?
        .with_target_names(targets.clone())?;
    println!(
        "{path}: {} rows, {} features → {:?}",
        data.n_rows(),
        data.n_features(),
        targets
    );

    // The paper's setting is 200 trees of depth 30 (ForestParams::paper()); 100 trees here.
    let params = ForestParams::new().n_trees(100).max_depth(Some(30)).seed(1);
    let cv = cross_validate(&data, &params, 5, 1)?;
    println!(
        "5-fold R²: {:.4} (per target {:.4?})",
        cv.mean.mean, cv.mean.per_output
    );

    let forest = Forest::fit(&data, &params)?;
    let names = forest.feature_names().unwrap_or_default().to_vec();
    for (name, importance) in names.iter().zip(forest.feature_importances()) {
        println!("importance of {name}: {importance:.3}");
    }
    let file = dir.path().join("model.bin");
    forest.save(&file)?;
    let loaded = Forest::load(&file)?;
    let fitted = r2_score(data.y(), &loaded.predict(data.x())?)?;
    println!(
        "saved to {}, reloaded; training R² {:.4}",
        file.display(),
        fitted.mean
    );
    let mut out = vec![0.0; loaded.n_outputs()];
    loaded.predict_into(data.x().row(0).unwrap_or_default(), &mut out)?;
    println!("first row predicts {out:.4?}");
    Ok(())
}
