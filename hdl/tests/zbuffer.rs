//! ZBuffer: depth test and ties, same-pixel pairs, consecutive-cycle forwarding, clear,
//! clipping, read-back, and a random stress run against a sequential reference.

use hdl::zbuffer::ZBuffer;
use rust_hdl::prelude::*;

#[derive(Clone, Copy, Debug, PartialEq)]
struct Px {
    x: u16,
    y: u16,
    z: u16,
    c: u32,
}

fn px(x: i32, y: i32, z: u16, c: u32) -> Option<Px> {
    Some(Px {
        x: x as u16,
        y: y as u16,
        z,
        c,
    })
}

#[derive(Debug, Default, PartialEq)]
struct Seen {
    /// Writes committed at the end of the cycle: (addr, depth, colour).
    w: [Option<(u32, u16, u32)>; 2],
    pending: bool,
    clr_busy: bool,
    rb: (u16, u32),
}

struct Bench {
    z: Box<ZBuffer>,
    w: usize,
}

impl Bench {
    fn new(w: usize, h: usize) -> Self {
        let mut z = Box::new(ZBuffer::new(w, h));
        z.connect_all();
        assert!(simulate(&mut *z, 100));
        Bench { z, w }
    }

    /// One cycle: requests formed now (`req`), clear start, read-back start.
    fn cycle(&mut self, req: [Option<Px>; 2], clr: Option<u32>, rb: Option<u32>) -> Seen {
        let z = &mut self.z;
        let set = |v: &mut Signal<In, Bit>,
                   x: &mut Signal<In, Bits<16>>,
                   y: &mut Signal<In, Bits<16>>,
                   d: &mut Signal<In, Bits<16>>,
                   c: &mut Signal<In, Bits<24>>,
                   p: Option<Px>| {
            let p = p.unwrap_or(Px {
                x: 0,
                y: 0,
                z: 0,
                c: 0,
            });
            v.next = req_valid(&p);
            x.next = (p.x as u64).into();
            y.next = (p.y as u64).into();
            d.next = (p.z as u64).into();
            c.next = (p.c as u64).into();
        };
        fn req_valid(p: &Px) -> bool {
            *p != Px {
                x: 0,
                y: 0,
                z: 0,
                c: 0,
            }
        }
        set(
            &mut z.in0_valid,
            &mut z.in0_x,
            &mut z.in0_y,
            &mut z.in0_z,
            &mut z.in0_colour,
            req[0],
        );
        set(
            &mut z.in1_valid,
            &mut z.in1_x,
            &mut z.in1_y,
            &mut z.in1_z,
            &mut z.in1_colour,
            req[1],
        );
        z.clr_start.next = clr.is_some();
        z.clr_colour.next = (clr.unwrap_or(0) as u64).into();
        z.rb_start.next = rb.is_some();
        z.rb_addr.next = (rb.unwrap_or(0) as u64).into();
        z.clock.next = false.into();
        assert!(simulate(&mut **z, 100));
        let w = |en: bool, addr: &DFF<Bits<32>>, d: &DFF<Bits<16>>, c: &DFF<Bits<24>>| {
            en.then(|| {
                (
                    addr.q.val().to_u32(),
                    d.q.val().to_u16(),
                    c.q.val().to_u32(),
                )
            })
        };
        let seen = Seen {
            w: [
                w(z.we0.val(), &z.req0_addr, &z.req0_z, &z.req0_colour),
                w(z.we1.val(), &z.req1_addr, &z.req1_z, &z.req1_colour),
            ],
            pending: z.pending.val(),
            clr_busy: z.clr_busy.val(),
            rb: (z.rb_depth.val().to_u16(), z.rb_colour.val().to_u32()),
        };
        z.clock.next = true.into();
        assert!(simulate(&mut **z, 100));
        seen
    }

    fn idle(&mut self) -> Seen {
        self.cycle([None, None], None, None)
    }

    fn entry(&self, x: usize, y: usize) -> (u16, u32) {
        self.z.peek(y * self.w + x)
    }
}

// Requests never use (x, y, z, c) = 0 in these tests: that value stands for "no request".

#[test]
fn depth_test_and_ties() {
    let mut b = Bench::new(8, 4);
    b.cycle([px(1, 1, 5, 0xa), None], None, None);
    let s = b.idle();
    assert_eq!(s.w[0], Some((9, 5, 0xa)));
    assert!(s.pending);
    b.cycle([px(1, 1, 3, 0xb), None], None, None); // farther: rejected
    assert_eq!(b.idle().w, [None, None]);
    b.cycle([None, px(1, 1, 5, 0xc)], None, None); // tie: first drawn stays
    assert_eq!(b.idle().w, [None, None]);
    b.cycle([None, px(1, 1, 6, 0xd)], None, None); // closer
    assert_eq!(b.idle().w[1], Some((9, 6, 0xd)));
    assert!(!b.idle().pending);
    assert_eq!(b.entry(1, 1), (6, 0xd));
}

#[test]
fn same_pixel_pair_port0_first() {
    let mut b = Bench::new(8, 4);
    // Port 1 closer: both write, port 1's value stays.
    b.cycle([px(2, 3, 5, 0x1), px(2, 3, 7, 0x2)], None, None);
    let s = b.idle();
    assert_eq!(s.w, [Some((26, 5, 0x1)), Some((26, 7, 0x2))]);
    assert_eq!(b.entry(2, 3), (7, 0x2));
    // Port 0 closer: only port 0.
    b.cycle([px(3, 3, 9, 0x3), px(3, 3, 8, 0x4)], None, None);
    assert_eq!(b.idle().w, [Some((27, 9, 0x3)), None]);
    assert_eq!(b.entry(3, 3), (9, 0x3));
    // Tie: port 0 wins.
    b.cycle([px(4, 3, 4, 0x5), px(4, 3, 4, 0x6)], None, None);
    assert_eq!(b.idle().w, [Some((28, 4, 0x5)), None]);
    assert_eq!(b.entry(4, 3), (4, 0x5));
}

#[test]
fn consecutive_cycles_forward() {
    let mut b = Bench::new(8, 4);
    // e: port 0 writes (1,0) z=5. e+1: port 0 z=4 must see 5 (rejected), port 1 z=6 wins.
    b.cycle([px(1, 0, 5, 0x10), None], None, None);
    let s = b.cycle([px(1, 0, 4, 0x11), px(1, 0, 6, 0x12)], None, None);
    assert_eq!(s.w[0], Some((1, 5, 0x10)));
    let s = b.cycle([None, px(1, 0, 6, 0x13)], None, None);
    assert_eq!(s.w, [None, Some((1, 6, 0x12))]);
    // The tie with the value written one cycle earlier (forwarded from port 1) is rejected.
    let s = b.idle();
    assert_eq!(s.w, [None, None]);
    assert_eq!(b.entry(1, 0), (6, 0x12));
    // Port 1 writes, then port 0 on the next cycle: colour and depth both forwarded.
    b.cycle([None, px(5, 2, 3, 0x20)], None, None);
    b.cycle([px(5, 2, 4, 0x21), None], None, None);
    let s = b.idle();
    assert_eq!(s.w[0], Some((21, 4, 0x21)));
    assert_eq!(b.entry(5, 2), (4, 0x21));
    // Every cycle on one pixel, alternating ports, increasing depth: all written.
    for k in 0..10u16 {
        let p = px(7, 3, 10 + k, 0x30 + k as u32);
        let req = if k % 2 == 0 { [p, None] } else { [None, p] };
        b.cycle(req, None, None);
    }
    b.idle();
    assert_eq!(b.entry(7, 3), (19, 0x39));
}

#[test]
fn clipping() {
    let mut b = Bench::new(8, 4);
    for (x, y) in [(-1, 0), (0, -1), (8, 0), (0, 4), (-32768, 2), (32767, 1)] {
        b.cycle([px(x, y, 9, 0x1), px(x, y, 9, 0x1)], None, None);
        let s = b.idle();
        assert!(s.pending, "clipped requests are still latched");
        assert_eq!(s.w, [None, None], "({x},{y})");
    }
    assert!((0..32).all(|a| b.z.peek(a) == (0, 0)));
    b.cycle([px(7, 3, 1, 0x2), None], None, None);
    assert_eq!(b.idle().w[0], Some((31, 1, 0x2)));
}

#[test]
fn clear_two_entries_per_cycle() {
    // 5 x 3 = 15 entries: 8 cycles, the last clearing entry 14 only.
    let mut b = Bench::new(5, 3);
    for a in 0..15u16 {
        b.cycle(
            [px((a % 5) as i32, (a / 5) as i32, 100 + a, 0xff), None],
            None,
            None,
        );
    }
    b.idle();
    let s = b.cycle([None, None], Some(0x123456), None);
    assert!(!s.clr_busy, "busy is state: not set in the issue cycle");
    for i in 1..8usize {
        // After cycle t+i-1: entries < 2i cleared, the others untouched.
        for a in 0..15usize {
            let want = if a < 2 * i {
                (0, 0x123456)
            } else {
                (100 + a as u16, 0xff)
            };
            assert_eq!(b.z.peek(a), want, "entry {a} after {i} clear cycles");
        }
        let s = b.idle();
        assert!(s.clr_busy, "cycle t+{i}");
    }
    assert!(!b.idle().clr_busy);
    assert!((0..15).all(|a| b.z.peek(a) == (0, 0x123456)));
    // A 1-entry buffer clears in its issue cycle and is never busy.
    let mut one = Bench::new(1, 1);
    one.cycle([px(0, 0, 3, 7), None], None, None);
    one.idle();
    assert!(!one.cycle([None, None], Some(5), None).clr_busy);
    assert!(!one.idle().clr_busy);
    assert_eq!(one.z.peek(0), (0, 5));
}

#[test]
fn read_back() {
    let mut b = Bench::new(8, 4);
    b.cycle(
        [px(3, 2, 0x777, 0xabcdef), px(4, 2, 0x55, 0x010203)],
        None,
        None,
    );
    b.idle();
    b.idle();
    for (addr, want) in [
        (19, (0x777, 0xabcdef)),
        (20, (0x55, 0x010203)),
        (0, (0, 0)),
        (32, (0, 0)),
        (u32::MAX, (0, 0)),
    ] {
        b.cycle([None, None], None, Some(addr));
        assert_eq!(b.idle().rb, want, "addr {addr}");
    }
}

/// Sequential reference: port 0 then port 1, one cycle after another.
fn reference_commit(
    mem: &mut [(u16, u32)],
    w: usize,
    h: usize,
    req: [Option<Px>; 2],
) -> [Option<(u32, u16, u32)>; 2] {
    let mut out = [None, None];
    for (p, r) in req.iter().enumerate() {
        let Some(r) = r else { continue };
        let (x, y) = (r.x as i16, r.y as i16);
        if x < 0 || y < 0 || x as usize >= w || y as usize >= h {
            continue;
        }
        let a = y as usize * w + x as usize;
        if r.z > mem[a].0 {
            mem[a] = (r.z, r.c);
            out[p] = Some((a as u32, r.z, r.c));
        }
    }
    out
}

#[test]
fn random_requests_match_the_sequential_reference() {
    let (w, h) = (5, 3);
    let mut b = Bench::new(w, h);
    let mut mem = vec![(0u16, 0u32); w * h];
    let mut seed = 0x1234_5678_9abc_def0u64;
    let mut rnd = |n: u32| {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 33) as u32) % n
    };
    let mut latched: [Option<Px>; 2] = [None, None];
    let mut writes = 0;
    for cycle in 0..3000 {
        let mut req = [None, None];
        let mut clr = None;
        let mut rb = None;
        if cycle % 300 == 299 && latched == [None, None] {
            clr = Some(0x0c0c0c);
        } else if cycle % 97 == 13 && latched == [None, None] {
            rb = Some(rnd((w * h + 2) as u32));
        } else {
            for r in req.iter_mut() {
                if rnd(4) != 0 {
                    // Mostly inside, a few clipped; depths in a small range for ties.
                    // Depths rise slowly so writes keep happening; rnd(4) gives ties.
                    let z = 1 + (cycle / 8) as u16 + rnd(4) as u16;
                    *r = px(
                        rnd(w as u32 + 2) as i32 - 1,
                        rnd(h as u32 + 2) as i32 - 1,
                        z,
                        1 + rnd(0xffffff),
                    );
                }
            }
        }
        let want = reference_commit(&mut mem, w, h, latched);
        let s = b.cycle(req, clr, rb);
        assert_eq!(s.w, want, "cycle {cycle}: writes of {latched:?}");
        writes += want.iter().flatten().count();
        if clr.is_some() {
            // Finish the clear (8 cycles) and mirror it.
            for _ in 1..8 {
                b.idle();
            }
            mem.iter_mut().for_each(|e| *e = (0, 0x0c0c0c));
        }
        if let Some(a) = rb {
            let s = b.idle();
            let want = mem.get(a as usize).copied().unwrap_or((0, 0));
            assert_eq!(s.rb, want, "cycle {cycle}: read-back of {a}");
        }
        latched = if clr.is_some() || rb.is_some() {
            [None, None]
        } else {
            req
        };
        for (a, e) in mem.iter().enumerate() {
            if latched == [None, None] || cycle % 7 == 0 {
                assert_eq!(b.z.peek(a), *e, "cycle {cycle}: entry {a}");
            }
        }
    }
    assert!(writes > 500, "{writes} writes");
}
