//! TEMPORARY timing harness (to be deleted).
use super::old_tmp::Course as OldCourse;
use super::Course;
use crate::math::{Real, Vec2};
use std::hint::black_box;
use std::time::Instant;

struct Inputs {
    a: Vec<Vec2>,
    rc: Vec<Vec2>,
    rd: Vec<Vec2>,
}

fn inputs(course: &Course, step: Real, n: usize, wiggle: Real) -> Inputs {
    let mut a = Vec::with_capacity(n);
    let mut rc = Vec::with_capacity(n);
    let mut rd = Vec::with_capacity(n);
    let mut s = 0.0;
    for k in 0..n {
        let (q, heading) = course.pose_at(s);
        let off = wiggle * (0.037 * k as Real).sin();
        let psi = heading + 0.2 * (0.023 * k as Real).sin();
        let p = q + Vec2::from_angle(heading).perp() * off;
        a.push(p);
        rc.push(p + Vec2::from_angle(psi) * 0.15);
        rd.push(Vec2::from_angle(psi).perp());
        s += step;
    }
    Inputs { a, rc, rd }
}

fn time<F: FnMut(usize) -> Real>(name: &str, n: usize, mut f: F) {
    let mut best = f64::INFINITY;
    for _ in 0..7 {
        let t0 = Instant::now();
        let mut acc = 0.0;
        for i in 0..n {
            acc += f(i);
        }
        black_box(acc);
        best = best.min(t0.elapsed().as_secs_f64() * 1e9 / n as f64);
    }
    println!("{name:40} {best:7.2} ns");
}

#[test]
fn bench_courses() {
    let n = 200_000;
    for (name, course, old) in [
        ("oval", Course::oval(4.0, 1.5), OldCourse::oval(4.0, 1.5)),
        ("circle", Course::circle(1.5), OldCourse::circle(1.5)),
    ] {
        println!("== {name}");
        let inp = inputs(&course, 0.005, n, 0.05);
        let mut h = 0usize;
        time("old nearest", n, |i| old.nearest(black_box(inp.a[i]), &mut h).lateral);
        let mut h = 0usize;
        time("old nearest+heading+curv", n, |i| {
            let nr = old.nearest(black_box(inp.a[i]), &mut h);
            nr.lateral + old.heading_at(nr.s) + old.curvature_at(nr.s)
        });
        let mut h = 0usize;
        time("old crossing", n, |i| old.crossing(black_box(inp.rc[i]), inp.rd[i], 0.08, &mut h).map_or(0.0, |c| c.t));
        let ss: Vec<Real> = { let mut h = 0usize; inp.a.iter().map(|&p| old.nearest(p, &mut h).s).collect() };
        time("old heading_at", n, |i| old.heading_at(black_box(ss[i])));
        time("old curvature_at", n, |i| old.curvature_at(black_box(ss[i])));
        time("atan2", n, |i| { let p = black_box(inp.a[i]); p.y.atan2(p.x) });
        time("sqrt", n, |i| { let p = black_box(inp.a[i]); (p.y*p.y+p.x*p.x).sqrt() });
        time("rem_euclid", n, |i| { let p = black_box(i as isize + 5); p.rem_euclid(black_box(4isize)) as Real });
        time("div", n, |i| { let p = black_box(inp.a[i]); p.y / p.x });
        time("old piece_at", n, |i| old.piece_at(black_box(ss[i])) as Real);
/*        let mut h = 0usize;
        time("new nearest", n, |i| course.nearest(black_box(inp.a[i]), &mut h).lateral);
        let mut h = 0usize;
        time("new nearest+heading+curv (fields)", n, |i| {
            let nr = course.nearest(black_box(inp.a[i]), &mut h);
            nr.lateral + nr.s + nr.heading + nr.curvature
        });
        let mut h = 0usize;
        time("new crossing", n, |i| course.crossing(black_box(inp.rc[i]), inp.rd[i], 0.08, &mut h).map_or(0.0, |c| c.t));
        let mut h = 0usize;
        time("new ruler_crossing", n, |i| {
            course.ruler_crossing(black_box(inp.rc[i]), inp.rd[i], 0.08, &mut h).map_or(0.0, |c| c.0)
        });
*/    }
}
