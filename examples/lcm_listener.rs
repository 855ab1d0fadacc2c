//! Prints the planner node's swing plans and foothold analyses as they arrive, one line
//! each: what a lab's own LCM node sees of exoplan. Any LCM URL works, a log file included:
//!
//! ```text
//! cargo run --example lcm_listener                          # LCM_DEFAULT_URL or liblcm's default
//! cargo run --example lcm_listener -- --url 'file://run.lcmlog?mode=r' --count 10
//! ```
//!
//! `--count N` stops after N messages, `--duration-s S` after S seconds; a played log stops
//! at its end. A message that does not decode is reported and skipped.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Parser;
use exoplan::config::LcmConfig;
use lcm_transport::{Lcm, SubscribeOptions, escape};
use lcm_types::exo::{FootholdAnalysisT, SwingPlanT};

#[derive(Parser)]
struct Args {
    /// LCM URL (default: LCM_DEFAULT_URL, else liblcm's default).
    #[arg(long)]
    url: Option<String>,
    /// Stop after this many messages.
    #[arg(long)]
    count: Option<u64>,
    /// Stop after this many seconds.
    #[arg(long)]
    duration_s: Option<f64>,
}

fn plan_line(m: &SwingPlanT) -> String {
    let status = match m.status {
        SwingPlanT::OPTIMAL => "optimal",
        SwingPlanT::FEASIBLE => "feasible",
        SwingPlanT::APPROXIMATE => "approximate",
        SwingPlanT::BLOCKED => "blocked",
        SwingPlanT::INFEASIBLE => "infeasible",
        _ => "unknown status",
    };
    if m.n == 0 {
        return format!("swing plan  {status} ({}): {}", m.backend, m.reason);
    }
    let peak = m.z_m.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (y0, y1) = (m.y_m[0], m.y_m[m.y_m.len() - 1]);
    format!(
        "swing plan  {status} ({}): y {y0:.3} -> {y1:.3} m, peak {peak:.3} m, {:.2} s, clearance {:.3} m, {} samples",
        m.backend,
        m.t_s[m.t_s.len() - 1],
        m.clearance_m,
        m.n
    )
}

fn analysis_line(m: &FootholdAnalysisT) -> String {
    let verdict = |v: i8| match v {
        FootholdAnalysisT::FREE => "free",
        FootholdAnalysisT::OBSTACLE => "obstacle",
        FootholdAnalysisT::BLOCKED => "blocked",
        FootholdAnalysisT::NO_VALID_WINDOW => "no-valid-window",
        FootholdAnalysisT::DROP => "drop",
        _ => "unknown verdict",
    };
    let track = |i: usize| {
        format!(
            "{} foothold {:.3} m max {:.3} m",
            verdict(m.verdict[i]),
            m.foothold_y_m[i],
            m.max_height_m[i]
        )
    };
    format!(
        "footholds   camera {:.3} m up, {} obstacles; left: {}; right: {}",
        m.camera_height_m,
        m.num_obstacles,
        track(0),
        track(1)
    )
}

fn run(args: Args) -> anyhow::Result<()> {
    let url = match args.url {
        Some(u) => u,
        None => exoplan::config::Config::default().lcm_url(),
    };
    let lcm = Lcm::new(&url).with_context(|| format!("opening LCM at {url}"))?;
    let channels = LcmConfig::default();
    let (plans, analyses) = (channels.swing_plan_channel, channels.footholds_channel);
    let sub = lcm.subscribe(
        &format!("{}|{}", escape(&plans), escape(&analyses)),
        SubscribeOptions::default(),
    )?;
    lcm.start()?;
    let started = Instant::now();
    let mut seen = 0;
    while args.count.is_none_or(|n| seen < n) {
        if args
            .duration_s
            .is_some_and(|d| started.elapsed().as_secs_f64() >= d)
        {
            break;
        }
        let Some(m) = sub.recv_timeout(Duration::from_millis(100)) else {
            if lcm.playback_done() {
                break;
            }
            continue;
        };
        seen += 1;
        let line = if *m.channel == *plans {
            m.decode::<SwingPlanT>().map(|p| plan_line(&p))
        } else {
            m.decode::<FootholdAnalysisT>().map(|a| analysis_line(&a))
        };
        match line {
            Ok(line) => println!("{line}"),
            Err(e) => println!("undecodable message on {}: {e}", m.channel),
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
