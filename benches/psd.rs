//! Welch's PSD's cost (run: `cargo bench --bench psd`), the FFT on rustfft's scalar
//! algorithms (Cargo.toml: realfft without its SIMD features, for the build's sake).
//!
//! A 10-minute record at 1 kHz (600 000 samples), a Hann window, the mean removed, half
//! overlap: the median of 15 runs for segments of 1024 (the size `identify` picks for 1 kHz),
//! 4096 and 1000 samples (not a power of two), against a baseline measured in the same run:
//! the same pass over the record's segments without their transforms (the mean removed and
//! the window applied, segment by segment).

use std::hint::black_box;
use std::time::Instant;

use cmdshape::identify::{Detrend, WelchWindow, welch};

/// Median wall time (ms) of `runs` calls of `f`.
fn median_ms(runs: usize, mut f: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[runs / 2]
}

fn main() {
    let fs = 1000.0;
    let n = 600_000;
    // Two modes and a little deterministic noise (a linear congruential generator).
    let mut state = 12345u64;
    let x: Vec<f64> = (0..n)
        .map(|k| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let noise = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            let t = k as f64 / fs;
            (2.0 * std::f64::consts::PI * 37.0 * t).sin()
                + 0.3 * (2.0 * std::f64::consts::PI * 91.0 * t).sin()
                + 0.1 * noise
        })
        .collect();
    println!("Welch PSD of {n} samples at {fs} Hz, Hann, mean removed, overlap 0.5, 15 runs:");
    for segment in [1024usize, 4096, 1000] {
        let psd_ms = median_ms(15, || {
            black_box(welch(
                black_box(&x),
                fs,
                segment,
                0.5,
                WelchWindow::Hann,
                Detrend::Mean,
            ));
        });
        let w: Vec<f64> = (0..segment)
            .map(|k| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / segment as f64).cos())
            .collect();
        let hop = segment / 2;
        let baseline_ms = median_ms(15, || {
            let mut buf = vec![0.0; segment];
            let mut start = 0;
            while start + segment <= x.len() {
                let seg = &x[start..start + segment];
                let mean = seg.iter().sum::<f64>() / segment as f64;
                for ((b, v), w) in buf.iter_mut().zip(seg).zip(&w) {
                    *b = (v - mean) * w;
                }
                black_box(&buf);
                start += hop;
            }
        });
        println!(
            "  segment {segment:5}: median {psd_ms:.2} ms; windowing alone {baseline_ms:.2} ms; ratio {:.1}",
            psd_ms / baseline_ms
        );
    }
}
