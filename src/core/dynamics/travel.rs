//! The deployment drive: the applied speed law and the ends of travel.
//!
//! The applied speed follows the command through the speed and
//! acceleration limits and, when the beam is to be held at full length or
//! is retracting, brakes so as to stop at the end of travel
//! (`v^2 <= 2 a_max (distance left)`). A sub-step that would cross
//! `max_length` or `min_length` is shortened to end exactly there, and the
//! event at its end is reported; the length advances by the trapezoidal
//! rule, `L2 = L1 + h (V1 + V2)/2`, as in the grid of the step.
//!
//! A length goal ([`super::Simulation::set_length_goal`]) is one more place
//! to stop at rest: the drive heads for the target at the goal's speed and
//! brakes toward it by the same law as toward an end of travel, so it
//! arrives there at rest, never past it (the tests integrate the plan and
//! compare with the minimum-time profile worked out independently).

use crate::core::params::{AtFullLength, DeploymentParams};

/// What happens at the end of a sub-step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum TravelEvent {
    None,
    ReachMax,
    ReachMin,
    /// At rest on the target of a length goal.
    ReachTarget,
}

/// What the drive follows: a commanded speed, or a length to stop at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum DriveCommand {
    /// [m/s], clamped to `max_speed` here.
    Speed(f64),
    /// Stop at rest at `target` [m], travelling at most `speed` [m/s].
    StopAt { target: f64, speed: f64 },
}

/// One sub-step of the drive: its length, the applied speed at its end and
/// the event there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DrivePlan {
    pub h: f64,
    pub end_speed: f64,
    pub event: TravelEvent,
}

/// The drive's plan for a sub-step of at most `h` from length `l1` at
/// applied speed `v1` under `command`.
///
/// Braking at an end of travel (a hold at full length, or the minimum
/// length) keeps the speed at the end of every sub-step within what the
/// acceleration limit can still stop in the distance left,
/// `v2^2 <= 2 a_max (d - h (v1 + v2)/2)`, whose largest root is
/// `v2 = (sqrt(a^2 h^2 + 8 a (d - h v1/2)) - a h) / 2`; once the drive can
/// stop within the sub-step (`v1^2 <= 2 a_max d`, `d <= h v1 / 2`) the
/// sub-step is shortened to the stop, `t = 2 d / v1`, and ends at the
/// bound at rest. The boom therefore arrives at an end of travel at zero
/// speed, without the impulsive stop a speed cap at the start of the step
/// left (it arrived at `sqrt(2 a_max a_max h^2)`-ish speeds of several cm/s).
///
/// For [`DriveCommand::StopAt`] the stop is the bound ahead, in the
/// direction of the target (which lies within the travel, so it comes
/// before either end); a drive at rest on it ends the goal at once.
pub(crate) fn plan(
    d: &DeploymentParams,
    l1: f64,
    v1: f64,
    command: DriveCommand,
    h: f64,
) -> DrivePlan {
    let a_max = d.max_acceleration;
    let (target, stop_at) = match aim(d, l1, v1, command, h) {
        Ok(aim) => aim,
        Err(arrived) => return arrived,
    };
    // Braking toward the bound ahead, in the direction of travel.
    let bound_ahead = if stop_at.is_some() {
        stop_at
    } else if target > 0.0 && d.at_full_length == AtFullLength::Hold {
        Some((d.max_length - l1, 1.0, TravelEvent::ReachMax))
    } else if target < 0.0 {
        Some((l1 - d.min_length, -1.0, TravelEvent::ReachMin))
    } else {
        None
    };
    let target = match bound_ahead {
        Some(bound) => match brake(bound, target, v1, a_max, h) {
            Ok(target) => target,
            Err(stop) => return stop,
        },
        None => target,
    };
    let v2 = v1 + (target - v1).clamp(-a_max * h, a_max * h);
    let l2 = l1 + 0.5 * h * (v1 + v2);
    if let DriveCommand::StopAt { target, .. } = command {
        // The braking curve ends at rest on the target to round-off (the
        // stop of the branch above missed by an ulp): that is the arrival.
        if on_target(target, l2, v2, a_max, h) {
            return DrivePlan {
                h,
                end_speed: 0.0,
                event: TravelEvent::ReachTarget,
            };
        }
    }
    // A goal's target passed (by round-off: the braking law keeps the
    // drive short of it) ends the sub-step on it, as a bound would.
    let passed_target = match command {
        DriveCommand::StopAt { target, .. } if (l2 - target) * (target - l1) > 0.0 => Some(target),
        _ => None,
    };
    let (bound, event) = if let Some(target) = passed_target {
        (target, TravelEvent::ReachTarget)
    } else if l2 > d.max_length {
        (d.max_length, TravelEvent::ReachMax)
    } else if l2 < d.min_length {
        (d.min_length, TravelEvent::ReachMin)
    } else {
        return DrivePlan {
            h,
            end_speed: v2,
            event: TravelEvent::None,
        };
    };
    end_on_bound(l1, v1, (v2 - v1) / h, h, bound, event)
}

/// A bound the drive brakes toward: the distance to it [m], the
/// direction of travel toward it (+1 or -1) and the event there.
type BoundAhead = (f64, f64, TravelEvent);

/// The speed the drive heads for under `command` from `l1`, `v1`, and for
/// a length goal the bound it stops at; or, for a goal already reached at
/// rest, the plan that ends it at once.
fn aim(
    d: &DeploymentParams,
    l1: f64,
    v1: f64,
    command: DriveCommand,
    h: f64,
) -> Result<(f64, Option<BoundAhead>), DrivePlan> {
    match command {
        DriveCommand::Speed(commanded) => Ok((commanded.clamp(-d.max_speed, d.max_speed), None)),
        DriveCommand::StopAt { target, speed } => {
            let gap = target - l1;
            if on_target(target, l1, v1, d.max_acceleration, h) {
                return Err(DrivePlan {
                    h: 0.0,
                    end_speed: 0.0,
                    event: TravelEvent::ReachTarget,
                });
            }
            let sign = if gap >= 0.0 { 1.0 } else { -1.0 };
            let speed = speed.min(d.max_speed);
            Ok((
                sign * speed,
                Some((gap.abs(), sign, TravelEvent::ReachTarget)),
            ))
        }
    }
}

/// The braking law toward `bound` (see [`plan`]): the speed to head for,
/// `target` capped so that the drive can still stop in the distance left;
/// or, once it can stop within the sub-step, the shortened sub-step that
/// ends at the bound at rest.
fn brake(bound: BoundAhead, target: f64, v1: f64, a_max: f64, h: f64) -> Result<f64, DrivePlan> {
    let (distance, sign, event) = bound;
    let distance = distance.max(0.0);
    let speed = sign * v1;
    // (The braking curve is followed exactly, so `v^2 = 2 a d` holds to
    // round-off on it. For a goal that round-off is allowed for in
    // length too: the length is a sum of thousands of increments, and
    // `v^2 - 2 a d`, constant along the curve, drifts by their
    // rounding, about 1e-12 m after 10^4 steps; without the allowance the
    // last sub-step ends a few nm past the target.)
    let slack = if event == TravelEvent::ReachTarget {
        GOAL_ROUND_OFF
    } else {
        0.0
    };
    if speed > 0.0
        && distance <= 0.5 * h * speed
        && speed * speed <= 2.0 * a_max * (distance + slack) * (1.0 + 1e-9)
    {
        return Err(DrivePlan {
            h: 2.0 * distance / speed,
            end_speed: 0.0,
            event,
        });
    }
    let left = distance - 0.5 * h * speed.max(0.0);
    let cap = if left > 0.0 {
        0.5 * ((a_max * a_max * h * h + 8.0 * a_max * left).sqrt() - a_max * h)
    } else {
        0.0
    };
    Ok(sign * (sign * target).min(cap))
}

/// The sub-step from `l1` at `v1` with the acceleration `acc` shortened to
/// end on `bound`, which it would cross within `h`: the time at which
/// `L(t) = l1 + v1 t + acc t^2 / 2` reaches it, by bisection on the
/// bracket `[0, h]` (sign change guaranteed).
fn end_on_bound(l1: f64, v1: f64, acc: f64, h: f64, bound: f64, event: TravelEvent) -> DrivePlan {
    let f = |t: f64| l1 + v1 * t + 0.5 * acc * t * t - bound;
    let (mut lo, mut hi) = (0.0, h);
    let f_lo = f(lo);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if (f(mid) > 0.0) == (f_lo > 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    DrivePlan {
        h: hi,
        end_speed: v1 + acc * hi,
        event,
    }
}

/// The fraction of a step below which a sub-step is not integrated: its
/// end event (if any) is applied at once, and a remainder without one ends
/// the step.
///
/// Such a sub-step is round-off of the stop time, not a motion: the
/// braking law's last sub-step ends at rest on the bound at `t = 2 d / v1`,
/// which in exact arithmetic is the whole sub-step (the curve is built so
/// that `v^2 = 2 a_max d` at every step's end) but is short of it by the
/// rounding of `d`, a difference of lengths of a metre, relative to `d`
/// (`a_max h^2 / 2`, under a micrometre): measured, 3.2e-13 s of a 2.5e-4 s
/// step (1.3e-9 of it) was left after the stop at full length. The
/// step's rate `(q2 - q1) / h` of so short a sub-step is the rounding of
/// the positions over `h` (`2e-16 m / 3e-13 s`, 7e-4 m/s), and its
/// momentum and kinetic energy with it: its energy audit failed by 2.3e-6
/// J (10 times the tolerance, growing as `1/h`), and as it was below
/// `min_time_step` it could not be cut, so the step was refused. Not
/// integrating it moves the state by at most `|u| 1e-6 h`, far below the
/// step's own error; the time still ends on the step's end. (The former
/// threshold, `1e-9`, left exactly such remainders; steps with none in
/// `(1e-9, 1e-6]` of the step are unchanged bit for bit.)
pub(crate) const NEGLIGIBLE_SUB_STEP: f64 = 1e-6;

/// The length round-off [m] allowed for when a goal's last sub-step
/// stops on its target (see the stop in [`plan`]): far above the drift of
/// the summed length (~1e-16 m a step), far below anything a drive or a
/// test resolves.
const GOAL_ROUND_OFF: f64 = 1e-9;

/// At rest on `target` to round-off: within `1e-12` of it (relative to
/// lengths of a metre) at a speed below `1e-9` of one sub-step's change.
fn on_target(target: f64, l: f64, v: f64, a_max: f64, h: f64) -> bool {
    (l - target).abs() <= 1e-12 * target.abs().max(1.0) && v.abs() <= 1e-9 * a_max * h
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drive() -> DeploymentParams {
        DeploymentParams {
            initial_length: 0.2,
            min_length: 0.1,
            max_length: 1.0,
            speed: 0.0,
            max_speed: 0.5,
            max_acceleration: 2.0,
            at_full_length: AtFullLength::Hold,
        }
    }

    /// The braking law stops at both ends of travel without overshoot and
    /// without an impulsive stop: integrated with the plan's own steps, the
    /// length ends on the bound at rest, never past it, and the speed never
    /// changes faster than the acceleration limit.
    #[test]
    fn brakes_to_a_stop_at_both_ends() {
        let d = drive();
        for (start, command) in [(0.2, 0.5), (0.9, -0.5)] {
            let (mut l, mut v) = (start, 0.0);
            let mut ended = TravelEvent::None;
            for _ in 0..100_000 {
                let p = plan(&d, l, v, DriveCommand::Speed(command), 1e-3);
                assert!((p.end_speed - v).abs() <= d.max_acceleration * p.h * (1.0 + 1e-12));
                l += 0.5 * p.h * (v + p.end_speed);
                v = p.end_speed;
                assert!(l <= d.max_length + 1e-12 && l >= d.min_length - 1e-12);
                let bound = [d.max_length, d.min_length][usize::from(start > 0.5)];
                if p.event != TravelEvent::None || (v == 0.0 && (l - bound).abs() < 1e-12) {
                    ended =
                        [TravelEvent::ReachMax, TravelEvent::ReachMin][usize::from(start > 0.5)];
                    break;
                }
            }
            assert_ne!(ended, TravelEvent::None, "from {start}: no end of travel");
            // At rest, on the bound: within a thousandth of one step's
            // speed change (the cap at the start of a step used to arrive at
            // 22 a_max h, 0.045 m/s, then stop impulsively).
            assert!(
                v.abs() <= 1e-3 * d.max_acceleration * 1e-3,
                "from {start}: {v}"
            );
            assert!((l - [d.max_length, d.min_length][usize::from(start > 0.5)]).abs() < 1e-12);
        }
    }

    /// Least time from `v0 >= 0` toward a target `gap` ahead to rest on it,
    /// with `|v| <= vmax` and `|dv/dt| <= a` (accelerate, perhaps cruise,
    /// brake): the independent closed form the drive is held to.
    fn least_time(gap: f64, v0: f64, vmax: f64, a: f64) -> f64 {
        let peak = ((2.0 * a * gap + v0 * v0) / 2.0).sqrt();
        if peak <= vmax {
            (peak - v0) / a + peak / a
        } else {
            let ramps = (2.0 * vmax * vmax - v0 * v0) / (2.0 * a);
            (vmax - v0) / a + vmax / a + (gap - ramps) / vmax
        }
    }

    /// A length goal, from many starts (at rest, moving toward the target
    /// slowly enough to stop, moving away from it), coarse and fine steps:
    /// integrated with the plan's own sub-steps, the boom never passes the
    /// target, never changes speed faster than the limit, ends on the
    /// target at rest with the goal's event, and, starting toward the
    /// target, takes at most two steps longer than the least time.
    #[test]
    fn a_length_goal_stops_on_its_target_never_past_it_in_near_least_time() {
        let d = drive();
        let a = d.max_acceleration;
        let mut cases = 0;
        for &h in &[1e-4, 1e-3, 1e-2, 5e-2] {
            for &(l0, target) in &[
                (0.2f64, 0.9f64),
                (0.9, 0.2),
                (0.5, 0.5001),
                (0.5, 0.4999),
                (0.1, 1.0),
            ] {
                for &speed in &[0.5, 0.05, 0.01] {
                    for &v0_fraction in &[0.0, 0.5, 1.0, -1.0] {
                        let gap = (target - l0).abs();
                        let toward = (target - l0).signum();
                        // Fastest start from which the stop is still possible.
                        let v_stop = (2.0 * a * gap).sqrt().min(speed);
                        let v0 = toward * v0_fraction * v_stop;
                        cases += 1;
                        if v0_fraction < 0.0 && (l0 == d.min_length || l0 == d.max_length) {
                            continue; // moving out of the travel
                        }
                        let cmd = DriveCommand::StopAt { target, speed };
                        let (mut l, mut v, mut t) = (l0, v0, 0.0);
                        let mut reached = false;
                        // Generous: turning back, then the way from rest.
                        let turn = 2.0 * v0.abs() / a;
                        let most = (turn + least_time(gap + v0 * v0 / a, 0.0, speed, a)) / h;
                        for _ in 0..(2.0 * most) as usize + 1000 {
                            let p = plan(&d, l, v, cmd, h);
                            // (The stop sub-step `2 d / v` divides a
                            // distance of ~1e-8 m known to ~1e-16 m: its
                            // speed change is exact to ~1e-12 m/s.)
                            // The last sub-step stops within the change one
                            // step allows (it may be shorter than a step).
                            let allowed = if p.event == TravelEvent::ReachTarget {
                                h
                            } else {
                                p.h
                            };
                            assert!(
                                (p.end_speed - v).abs() <= a * allowed * (1.0 + 1e-9) + 1e-11,
                                "h {h} from {l0} at {v0}: speed jump {} in {}",
                                p.end_speed - v,
                                p.h
                            );
                            l += 0.5 * p.h * (v + p.end_speed);
                            v = p.end_speed;
                            t += p.h;
                            let past = (l - target) * toward;
                            assert!(
                                past <= 1e-12,
                                "h {h} from {l0} at {v0} to {target}: passed by {past}"
                            );
                            if p.event == TravelEvent::ReachTarget {
                                // The event leaves the boom at rest there
                                // (the core's `apply_event`): a change
                                // within what one step allows.
                                assert!(v.abs() <= a * h * (1.0 + 1e-9), "arrived at {v}");
                                v = 0.0;
                                reached = true;
                                break;
                            }
                            assert_eq!(p.event, TravelEvent::None, "h {h} from {l0} at {v0}");
                        }
                        assert!(
                            reached,
                            "h {h} from {l0} at {v0} to {target} at {speed}: never arrived \
                             (at {l}, {v} after {t} s)"
                        );
                        assert!((l - target).abs() <= 1e-12 && v == 0.0, "{l} {v}");
                        if v0 * toward >= 0.0 {
                            let least = least_time(gap, v0.abs(), speed, a);
                            assert!(
                                t >= least * (1.0 - 1e-9) - 1e-12 && t <= least + 2.0 * h,
                                "h {h} from {l0} at {v0} to {target} at {speed}: \
                                 {t} s, least {least} s"
                            );
                        }
                    }
                }
            }
        }
        assert_eq!(cases, 4 * 5 * 3 * 4);
    }

    /// Regression (the refused arrival at full length at h = 2.5e-4 s): the
    /// braking law's stop sub-step `2 d / v1` falls short of the step by
    /// the rounding of the distance left, and the remainder it leaves is
    /// far too short to integrate (its rate `(q2 - q1)/h` is the rounding
    /// of the positions). Driven as the core's step loop drives it (the
    /// deploy, pause, deploy schedule of `tests/spatial_deploy_small_steps.rs`:
    /// 20 m/s^2, 0.5 m/s, from 0.5 m to 1 m), the stop leaves a remainder
    /// of 3.2e-13 s, 1.3e-9 of the step: above the former threshold of a
    /// negligible sub-step (1e-9 of the step), within the present one.
    #[test]
    fn the_stop_at_full_length_leaves_only_a_negligible_remainder() {
        let d = DeploymentParams {
            initial_length: 0.5,
            min_length: 0.2,
            max_length: 1.0,
            speed: 0.0,
            max_speed: 0.5,
            max_acceleration: 20.0,
            at_full_length: AtFullLength::Hold,
        };
        let h: f64 = 2.5e-4;
        let (mut l, mut v) = (d.initial_length, 0.0);
        let mut leftover = None;
        for k in 0..(1.3 / h).round() as usize {
            let t = k as f64 * h;
            let command = if (0.5..0.7).contains(&t) { 0.0 } else { 0.5 };
            let mut remaining = h;
            while remaining > 1e-12 * h {
                let p = plan(&d, l, v, DriveCommand::Speed(command), remaining);
                l += 0.5 * p.h * (v + p.end_speed);
                v = p.end_speed;
                remaining -= p.h;
                if p.event == TravelEvent::ReachMax {
                    (l, v) = (d.max_length, 0.0);
                    leftover = Some(remaining);
                }
                if p.h <= NEGLIGIBLE_SUB_STEP * h {
                    break;
                }
            }
        }
        let leftover = leftover.expect("never reached full length");
        assert!(
            leftover > 1e-9 * h && leftover <= NEGLIGIBLE_SUB_STEP * h,
            "the stop left {leftover:e} s of a {h:e} s step"
        );
        assert_eq!((l, v), (d.max_length, 0.0));
    }

    /// On its target at rest, a goal ends at once, taking no time.
    #[test]
    fn a_goal_on_the_spot_ends_at_once() {
        let p = plan(
            &drive(),
            0.5,
            0.0,
            DriveCommand::StopAt {
                target: 0.5,
                speed: 0.1,
            },
            1e-3,
        );
        assert_eq!(
            (p.h, p.end_speed, p.event),
            (0.0, 0.0, TravelEvent::ReachTarget)
        );
    }
}
