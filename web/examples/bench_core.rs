//! The native side of the console's "core step time, wasm against native" figure: the same
//! workload as `Console.bench_core(n)` in the browser. Run with
//! `cargo run --release -p headcal-web --example bench_core -- 20`.

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(20);
    headcal_web::bench::calibrations(2); // warm-up
    let t0 = std::time::Instant::now();
    let its = headcal_web::bench::calibrations(n);
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    println!(
        "native-core: {{\"calibrations\":{n},\"ms\":{ms:.2},\"iterations\":{its},\"ms_per_iteration\":{:.4}}}",
        ms / its as f64
    );
}
