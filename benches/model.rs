//! The LSTM's hot paths, one core: a loss gradient by backpropagation over 1000 samples, an
//! open-loop simulation of 1000 samples, and window Jacobians of the lengths the adapter uses
//! (N = 5, 10, 20, plus the initial sample). Run with `cargo bench --bench model`.

use lifelong::models::{Lstm, LstmConfig, RecurrentModel, SplitMix64, WindowJacobian, Workspace};
use std::time::Instant;

/// The mean time of `f` over `reps` calls, in microseconds.
fn micros_per_call(reps: usize, mut f: impl FnMut()) -> f64 {
    let start = Instant::now();
    for _ in 0..reps {
        f();
    }
    start.elapsed().as_secs_f64() / reps as f64 * 1e6
}

fn main() {
    let model = Lstm::new(LstmConfig::default(), 6, 4, 1).expect("the default LSTM");
    let mut rng = SplitMix64::new(2);
    let mut random = |n: usize| (0..n).map(|_| rng.symmetric(1.0)).collect::<Vec<f64>>();
    let (inputs, targets) = (random(1000 * 6), random(1000 * 4));
    let x0 = model.initial_state();
    let mut workspace = Workspace::new();
    let mut grad = vec![0.0; model.n_params()];
    let gradient = micros_per_call(200, || {
        model.loss_and_gradient_in(&mut workspace, &x0, &inputs, &targets, 50, &mut grad).expect("a loss");
    });
    println!("loss_and_gradient T=1000: {gradient:.1} us");
    let simulate = micros_per_call(200, || {
        model.simulate(&x0, &inputs).expect("a simulation");
    });
    println!("simulate T=1000: {simulate:.1} us");
    let mut jacobian = WindowJacobian::empty();
    for window in [6, 11, 21] {
        let t = micros_per_call(5000, || {
            model
                .window_jacobian_in(&mut workspace, &x0, &inputs[..window * 6], &mut jacobian)
                .expect("a Jacobian");
        });
        println!("window_jacobian T={window}: {t:.1} us");
    }
    let allocating = micros_per_call(5000, || {
        model.window_jacobian(&x0, &inputs[..11 * 6]).expect("a Jacobian");
    });
    println!("window_jacobian (allocating) T=11: {allocating:.1} us");
}
