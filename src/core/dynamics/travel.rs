//! The deployment drive: the applied speed law and the ends of travel.
//!
//! The applied speed follows the command through the speed and
//! acceleration limits and, when the beam is to be held at full length or
//! is retracting, brakes so as to stop at the end of travel
//! (`v^2 <= 2 a_max (distance left)`). A sub-step that would cross
//! `max_length` or `min_length` is shortened to end exactly there, and the
//! event at its end is reported; the length advances by the trapezoidal
//! rule, `L2 = L1 + h (V1 + V2)/2`, as in the grid of the step.

use crate::core::params::{AtFullLength, DeploymentParams};

/// What happens at the end of a sub-step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum TravelEvent {
    None,
    ReachMax,
    ReachMin,
}

/// One sub-step of the drive: its length, the applied speed at its end and
/// the event there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct DrivePlan {
    pub h: f64,
    pub end_speed: f64,
    pub event: TravelEvent,
}

/// The drive's plan for a sub-step of at most `h` from length `l1` at
/// applied speed `v1` under the command `commanded`.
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
pub(super) fn plan(d: &DeploymentParams, l1: f64, v1: f64, commanded: f64, h: f64) -> DrivePlan {
    let a_max = d.max_acceleration;
    let target = commanded.clamp(-d.max_speed, d.max_speed);
    // Braking toward the bound ahead, in the direction of travel.
    let bound_ahead = if target > 0.0 && d.at_full_length == AtFullLength::Hold {
        Some((d.max_length - l1, 1.0, TravelEvent::ReachMax))
    } else if target < 0.0 {
        Some((l1 - d.min_length, -1.0, TravelEvent::ReachMin))
    } else {
        None
    };
    let mut target = target;
    if let Some((distance, sign, event)) = bound_ahead {
        let distance = distance.max(0.0);
        let speed = sign * v1;
        // (The braking curve is followed exactly, so `v^2 = 2 a d` holds to
        // round-off on it.)
        if speed > 0.0
            && distance <= 0.5 * h * speed
            && speed * speed <= 2.0 * a_max * distance * (1.0 + 1e-9)
        {
            return DrivePlan {
                h: 2.0 * distance / speed,
                end_speed: 0.0,
                event,
            };
        }
        let left = distance - 0.5 * h * speed.max(0.0);
        let cap = if left > 0.0 {
            0.5 * ((a_max * a_max * h * h + 8.0 * a_max * left).sqrt() - a_max * h)
        } else {
            0.0
        };
        target = sign * (sign * target).min(cap);
    }
    let v2 = v1 + (target - v1).clamp(-a_max * h, a_max * h);
    let l2 = l1 + 0.5 * h * (v1 + v2);
    let acc = (v2 - v1) / h;
    let (bound, event) = if l2 > d.max_length {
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
    // Time at which L(t) = l1 + v1 t + acc t^2 / 2 reaches the bound:
    // bisection on the bracket [0, h] (sign change guaranteed).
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
                let p = plan(&d, l, v, command, 1e-3);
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
}
