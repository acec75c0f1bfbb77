//! `softbead plot DIR`: a run directory's plots drawn again from its
//! `series.csv` and its last particle surface file (the sweep directory's are tested with the sweep, in
//! sweep_interrupt.rs); anything else is refused with exit code 2.

mod run_support;
mod sweep_support;

use run_support::*;
use sweep_support::png_size;

#[test]
fn plot_redraws_a_run_directorys_plots_from_series_csv() {
    let dir = scratch("plot-run");
    let out = dir.join("run");
    expect_code(&run_tiny(&out, &["--set", "run.strain=0.1"]), 0);
    let plots = ["D.png", "theta.png", "yc.png", "shape.png"];
    let before: Vec<Vec<u8>> = plots
        .iter()
        .map(|p| std::fs::read(out.join(p)).unwrap())
        .collect();
    for p in plots {
        std::fs::remove_file(out.join(p)).unwrap();
    }
    let result = softbead().arg("plot").arg(&out).output().unwrap();
    expect_code(&result, 0);
    let listed = String::from_utf8_lossy(&result.stdout).to_string();
    for (p, old) in plots.iter().zip(&before) {
        assert!(png_size(&out.join(p)).0 > 0, "{p}");
        assert!(listed.contains(p), "{listed}");
        // The same rows give the same picture as the run drew.
        assert_eq!(&std::fs::read(out.join(p)).unwrap(), old, "{p}");
    }

    // Not a run or sweep directory, or no directory at all: exit 2.
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    for target in [empty.clone(), dir.join("missing")] {
        let result = softbead().arg("plot").arg(&target).output().unwrap();
        expect_code(&result, 2);
        let message = stderr(&result);
        assert!(message.contains(&target.display().to_string()), "{message}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}
