//! The modes merged over channels: low-quality ones stay out.

use std::f64::consts::PI;

use cmdshape::identify::{
    ChannelDecay, ChannelResult, DampingMethod, DecayVerdict, Mode, Psd, merged_modes,
};

fn mode(f: f64, amplitude: f64, low_quality: bool) -> Mode {
    Mode {
        omega: 2.0 * PI * f,
        frequency_hz: f,
        damping_ratio: 0.02,
        amplitude,
        quality: if low_quality { 0.1 } else { 0.9 },
        damping_method: DampingMethod::HalfPower,
        harmonic_of: None,
        low_quality,
    }
}

#[test]
fn low_quality_modes_stay_out_of_the_merged_list() {
    let channel = |modes| ChannelResult {
        name: "x".into(),
        sample_rate: 100.0,
        psd: Psd {
            frequency_hz: vec![0.0, 1.0],
            power: vec![0.0, 1.0],
        },
        modes,
        free_decay: ChannelDecay {
            fitted: false,
            verdict: DecayVerdict::Off,
            windows: Vec::new(),
        },
    };
    let (modes, damping) = merged_modes(&[
        channel(vec![mode(10.0, 1.0, false), mode(31.0, 0.9, true)]),
        channel(vec![mode(10.1, 0.5, false), mode(20.0, 0.2, false)]),
    ]);
    let hz: Vec<f64> = modes.iter().map(|w| w / (2.0 * PI)).collect();
    assert_eq!(hz.len(), 2, "{hz:?}");
    assert!((hz[0] - 10.0).abs() < 1e-12 && (hz[1] - 20.0).abs() < 1e-12);
    assert_eq!(damping, vec![0.02, 0.02]);
}
