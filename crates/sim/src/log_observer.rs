//! Logging a closed-loop run: every [`LogSink`] observes the runner's ticks.

use poise_log::{LogSample, LogSink, LoggerConfig};

use crate::runner::{AxisTick, TickObserver, AXIS_NAMES};

/// The logger settings for a run with `axis_count` axes (named x, y) and horizon `n`.
pub fn run_logger_config(n: usize, axis_count: usize) -> LoggerConfig {
    let mut config = LoggerConfig::new(n);
    // An offline loop waits for the writer rather than lose a tick.
    config.when_full = poise_log::WhenFull::Wait;
    config.axis_names = AXIS_NAMES[..axis_count.min(AXIS_NAMES.len())]
        .iter()
        .map(|s| s.to_string())
        .collect();
    config
}

/// Adapts a [`LogSink`] to the runner's [`TickObserver`]: each tick becomes one
/// [`LogSample`], filled in place (no allocation, never blocks).
pub struct LogObserver<S: LogSink> {
    pub sink: S,
}

impl<S: LogSink> LogObserver<S> {
    pub fn new(sink: S) -> Self {
        Self { sink }
    }

    pub fn into_inner(self) -> S {
        self.sink
    }
}

/// Writes one axis of a tick into a recycled sample slot.
pub fn fill_sample(sample: &mut LogSample, t: f64, axes: &[AxisTick<'_>]) {
    sample.t = t;
    sample.axis_count = axes.len().min(sample.axes.len());
    for (slot, a) in sample.axes.iter_mut().zip(axes) {
        let m = a.measurement;
        slot.x = m.x;
        slot.xd = m.xd;
        slot.xdd = m.xdd;
        slot.p = m.p;
        slot.cp = a.cp;
        slot.pref = a.pref;
        slot.cp_ref = a.cp_ref;
        slot.pmin = a.pmin;
        slot.pmax = a.pmax;
        slot.u0 = a.u0;
        slot.cop_rate_cmd = a.cop_rate_cmd;
        slot.cop_rate_applied = a.cop_rate_applied;
        slot.next_cop = a.next_cop;
        let n = slot.predicted_cop.len().min(a.predicted_cop.len());
        slot.predicted_cop[..n].copy_from_slice(&a.predicted_cop[..n]);
        slot.predicted_cop[n..].fill(f64::NAN);
        slot.status = a.status.label();
        slot.source = a.source.label();
        slot.iterations = a.iterations;
        slot.solve_time_us = a.solve_time_us;
        slot.primal_residual = a.primal_residual;
        slot.a_ext = a.a_ext;
    }
}

impl<S: LogSink> TickObserver for LogObserver<S> {
    fn on_tick(&mut self, t: f64, axes: &[AxisTick<'_>]) {
        if self.sink.enabled() {
            self.sink.record_with(|s| fill_sample(s, t, axes));
        }
    }
}
