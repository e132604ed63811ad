//! Exactness and input checks of the observation layer (no simulation).

use granfluid::observe::correlate::{BlockCorrelator, direct_correlation};
use granfluid::observe::phase::C64;
use granfluid::observe::{
    CollectiveConfig, Correlators, Observable, ObserveConfig, ObserveError, QGrid, RunMeta,
    SelfConfig,
};

fn series(n: usize, seed: u64) -> Vec<C64> {
    let mut x = seed.wrapping_mul(0x9E3779B97F4A7C15) | 1;
    let mut u = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    // A correlated signal (random walk plus noise) with a non-zero mean, like ρ_q of a fluid.
    let mut w = [0.0, 0.0];
    (0..n)
        .map(|_| {
            w[0] = 0.9 * w[0] + u();
            w[1] = 0.9 * w[1] + u();
            [3.0 + w[0] + 0.3 * u(), -1.0 + w[1] + 0.3 * u()]
        })
        .collect()
}

/// The blocked FFT correlation equals the direct O(n·M) double sum, lag by lag, to 1e-12
/// relative to C(0), for runs shorter than the lag, about one block, and many blocks, and the
/// counts are n − τ.
#[test]
fn fft_correlation_equals_direct_sum() {
    for (n, m) in [
        (5, 8),
        (1, 3),
        (40, 7),
        (64, 31),
        (100, 31),
        (1000, 50),
        (777, 128),
    ] {
        let channels: Vec<Vec<C64>> = (0..3).map(|c| series(n, 17 + c as u64)).collect();
        let mut bc = BlockCorrelator::new(3, m);
        for t in 0..n {
            let x: Vec<C64> = channels.iter().map(|s| s[t]).collect();
            bc.push(&x);
        }
        bc.finish();
        for (ch, s) in channels.iter().enumerate() {
            let direct = direct_correlation(s, m);
            let fft = bc.channel(ch);
            let scale = direct[0][0].abs();
            for tau in 0..=m {
                for c in 0..2 {
                    let d = (fft[tau][c] - direct[tau][c]).abs();
                    assert!(
                        d <= 1e-12 * scale,
                        "n = {n}, M = {m}, ch {ch}, τ = {tau}: fft {:?} direct {:?}",
                        fft[tau],
                        direct[tau]
                    );
                }
            }
        }
        for tau in 0..=m {
            assert_eq!(
                bc.counts()[tau],
                n.saturating_sub(tau) as u64,
                "n = {n}, τ = {tau}"
            );
        }
    }
}

fn meta() -> RunMeta {
    RunMeta {
        eta: 0.1,
        eps: 1.0,
        n: 100,
        seed: 1,
        run: 0,
    }
}

/// Bad input is refused with a message that names the option, the value and the range.
#[test]
fn bad_input_names_option_value_and_range() {
    let msg = |e: ObserveError| e.to_string();
    let e = msg(Observable::parse_list("msd,fqq").unwrap_err());
    assert!(
        e.contains("--observe") && e.contains("fqq") && e.contains("msd, fs, fqt"),
        "{e}"
    );
    let e = msg(QGrid::new(
        10.0,
        &[-0.5],
        &granfluid::observe::ShellOptions::with_cap(10),
    )
    .unwrap_err());
    assert!(e.contains("--q = -0.5") && e.contains("0 < q ≤ 40"), "{e}");
    let mut c = CollectiveConfig::for_run(10.0);
    c.sample_dt = 0.0;
    let e = msg(c.validate().unwrap_err());
    assert!(
        e.contains("--sample-dt = 0") && e.contains("sample-dt > 0"),
        "{e}"
    );
    let mut c = CollectiveConfig::for_run(10.0);
    c.max_lag = 0.01;
    let e = msg(c.validate().unwrap_err());
    assert!(e.contains("--max-lag = 0.01"), "{e}");
    let mut s = SelfConfig::for_run(10.0);
    s.origin_dt = -1.0;
    assert!(msg(s.validate().unwrap_err()).contains("--origin-dt = -1"));
    // A q whose bin holds no lattice vector.
    let cfg = ObserveConfig::new(vec![Observable::Fqt], vec![0.01], 10.0);
    let e = msg(Correlators::new(cfg, meta(), 10.0).unwrap_err());
    assert!(e.contains("--q = 0.01") && e.contains("2π/L"), "{e}");
    // fqt without any q.
    let cfg = ObserveConfig::new(vec![Observable::Fqt], vec![], 10.0);
    assert!(msg(Correlators::new(cfg, meta(), 10.0).unwrap_err()).contains("--q"));
    // The self part's memory limit: N = 2·10⁵ with 1000 stored origins needs 4.5 GiB.
    let mut cfg = ObserveConfig::new(vec![Observable::Msd], vec![], 1000.0);
    cfg.self_part.origin_dt = 0.5;
    let mut m = meta();
    m.n = 200_000;
    let e = msg(Correlators::new(cfg, m, 100.0).unwrap_err());
    assert!(e.contains("MiB") && e.contains("--self-mem-mib"), "{e}");
}

/// The documented memory formula of the self part, and that the default plan for the paper's
/// N = 2·10⁵ stays far below 2 GiB.
#[test]
fn self_part_memory_formula() {
    let s = SelfConfig::for_run(1000.0);
    assert_eq!(s.max_origins(), 11);
    assert_eq!(s.memory_bytes(200_000), 24 * 200_000 * 12);
    assert!(s.memory_bytes(200_000) < 2 << 30);
}

/// Tables without the identity columns (for hive-style stores) keep every other column.
#[test]
fn tables_without_identity_columns() {
    let cfg = ObserveConfig::new(vec![Observable::Msd, Observable::Sq], vec![1.0], 1.0);
    let mut c = Correlators::new(cfg, meta(), 10.0).unwrap();
    let results = c.results();
    assert_eq!(results.len(), 2);
    for r in results {
        let a = r.rows.clone().into_table(Some(&r.meta));
        let b = r.rows.into_table(None);
        for id in granfluid::schema::IDENTITY_COLUMNS {
            assert!(
                a.column(id).is_some() && b.column(id).is_none(),
                "{:?} {id}",
                r.observable
            );
        }
        assert_eq!(a.columns.len(), b.columns.len() + 5);
    }
}
