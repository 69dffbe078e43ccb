//! `Machine::run_until`: the poll callback sees the cycles run every `POLL_CYCLES`, stopping
//! is an `Interrupted` outcome at that boundary, and the VCD is finished there.

mod sim_util;
use sim_util::*;

fn forever() -> Machine {
    let mut b = ImageBuilder::new();
    b.op(Instr::J { target: 0 });
    Machine::with_image(&small_cfg(), &b.build()).unwrap()
}

#[test]
fn polls_every_poll_cycles_and_stops_on_request() {
    let mut m = forever();
    let mut seen = Vec::new();
    let r = m
        .run_until(1 << 40, &mut |c| {
            seen.push(c);
            seen.len() < 3
        })
        .unwrap();
    let p = Machine::POLL_CYCLES;
    assert_eq!(seen, [p, 2 * p, 3 * p]);
    assert_eq!(r.outcome, Outcome::Interrupted);
    assert_eq!((r.cycles, r.max_cycles), (3 * p, 1 << 40));
    assert!(r.to_string().starts_with(&format!(
        "interrupted after {} cycles (of at most {})",
        3 * p,
        1u64 << 40
    )));
}

#[test]
fn limit_and_halt_win_over_polling() {
    // The limit is reached between polls: no final poll, a cycle-limit outcome.
    let mut m = forever();
    let mut polls = 0;
    let r = m
        .run_until(Machine::POLL_CYCLES + 10, &mut |_| {
            polls += 1;
            true
        })
        .unwrap();
    assert_eq!(
        (r.outcome, r.cycles, polls),
        (Outcome::CycleLimit, Machine::POLL_CYCLES + 10, 1)
    );
    // A halting program never sees a stop request.
    let mut b = ImageBuilder::new();
    b.op(Instr::Halt);
    let mut m = Machine::with_image(&small_cfg(), &b.build()).unwrap();
    let r = m.run_until(1000, &mut |_| false).unwrap();
    assert_eq!(r.outcome, Outcome::Halted);
}

#[test]
fn interrupted_run_finishes_the_vcd_at_the_stopping_cycle() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("sim-interrupt");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("int.vcd");
    let mut m = forever();
    m.open_vcd(&path).unwrap();
    let r = m.run_until(1 << 40, &mut |_| false).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let last = text
        .lines()
        .rev()
        .find_map(|l| l.strip_prefix('#'))
        .unwrap();
    assert_eq!(last.parse::<u64>().unwrap(), 10 * r.cycles);
}
