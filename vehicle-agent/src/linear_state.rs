//! A follower's memory between two steps as a vector of numbers, for the linear analysis of
//! the sampled closed loop (`platoon::linear`: the Jacobian of the whole string's one-step
//! map, by finite differences of the real per-step code).
//!
//! What is in it (fixed layout, [`FOLLOWER_STATE`] numbers): the filtered curvature of
//! Algorithm 1; the three observers' [`Aismdob::linear_state`] (x, y, theta; zeros for a law
//! without observer); the newest beacon of the predecessor and of the rear neighbour (v, omega,
//! e_x, e_y, e_theta; zeros when there is none). Left out, because they do not act on the
//! command on the nominal path (every beacon fresh, the sensor sees the predecessor, cruise
//! speed): the predecessor estimator of the degraded modes, the coupling's ramp, the last pose
//! kept for dead reckoning, the rear predictor; and gamma-hat of (17) (a parameter, see
//! [`Aismdob::linear_state`]).

use crate::agent::VehicleAgent;
use crate::follower::FollowerAgent;
use crate::method::Law;
use platoon_model::Beacon;

/// How many numbers [`FollowerAgent::linear_state`] writes.
pub const FOLLOWER_STATE: usize = 1 + 12 + 5 + 5;

fn beacon_state(b: Option<&Beacon>, out: &mut Vec<f64>) {
    match b {
        Some(b) => out.extend_from_slice(&[b.v, b.omega, b.e_x, b.e_y, b.e_theta]),
        None => out.extend_from_slice(&[0.0; 5]),
    }
}

fn set_beacon_state(b: Option<&mut Beacon>, x: &[f64]) {
    if let Some(b) = b {
        [b.v, b.omega, b.e_x, b.e_y, b.e_theta] = [x[0], x[1], x[2], x[3], x[4]];
    }
}

impl FollowerAgent {
    /// Appends the follower's memory (module docs) to `out`.
    pub fn linear_state(&self, out: &mut Vec<f64>) {
        out.push(self.curvature.value());
        match &self.law {
            Law::Proposed(l) => {
                for o in l.observers() {
                    out.extend_from_slice(&o.linear_state());
                }
            }
            _ => out.extend_from_slice(&[0.0; 12]),
        }
        beacon_state(self.pred.newest(), out);
        beacon_state(self.rear.newest(), out);
    }

    /// Sets the memory from `x` (the layout of [`FollowerAgent::linear_state`], at least
    /// [`FOLLOWER_STATE`] numbers); what the follower does not have is ignored.
    pub fn set_linear_state(&mut self, x: &[f64]) {
        self.curvature.set_value(x[0]);
        if let Law::Proposed(l) = &mut self.law {
            for (p, o) in l.observers_mut().iter_mut().enumerate() {
                let s = &x[1 + 4 * p..5 + 4 * p];
                o.set_linear_state([s[0], s[1], s[2], s[3]]);
            }
        }
        set_beacon_state(self.pred.newest_mut(), &x[13..18]);
        set_beacon_state(self.rear.newest_mut(), &x[18..23]);
    }
}

impl VehicleAgent {
    /// The follower's [`FollowerAgent::linear_state`]; nothing for the leader (it drives the
    /// reference (40) open loop: an input of the string, not a state of it).
    pub fn linear_state(&self, out: &mut Vec<f64>) {
        if let VehicleAgent::Follower(f) = self {
            f.linear_state(out);
        }
    }

    /// Sets the follower's memory ([`FollowerAgent::set_linear_state`]).
    pub fn set_linear_state(&mut self, x: &[f64]) {
        if let VehicleAgent::Follower(f) = self {
            f.set_linear_state(x);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use platoon_model::{Scenario, SensorSample};

    #[test]
    fn the_linear_state_reads_back_what_was_set_and_acts_on_the_next_command() {
        let s = Scenario::paper_sim();
        let mut a = VehicleAgent::new(&s, 2);
        let sensor = SensorSample {
            v: 3.0,
            has_predecessor: 1,
            ..SensorSample::default()
        };
        let b = a.announce(&sensor);
        a.receive(crate::neighbours::Side::Predecessor, &b);
        a.receive(crate::neighbours::Side::Rear, &b);
        a.step(&sensor);
        let mut x = Vec::new();
        a.linear_state(&mut x);
        assert_eq!(x.len(), FOLLOWER_STATE);
        let y: Vec<f64> = (0..FOLLOWER_STATE).map(|i| 0.01 * i as f64 + 0.5).collect();
        let mut changed = a.clone();
        changed.set_linear_state(&y);
        let mut back = Vec::new();
        changed.linear_state(&mut back);
        assert_eq!(back, y);
        // each part acts on the next step's command: the predecessor's speed (index 13) is
        // fed forward by Phi of (7), the observers' e-hat (index 1) enters eps of (16)
        let mut next = sensor;
        next.step = 1;
        let base = a.clone().step(&next).control;
        for i in [0, 1, 13, 20] {
            let mut p = a.clone();
            let mut z = x.clone();
            z[i] += 1e-3;
            p.set_linear_state(&z);
            let c = p.step(&next).control;
            assert!(
                c.u != base.u || c.omega != base.omega,
                "index {i} does not act"
            );
        }
        // the leader has none
        let mut leader = Vec::new();
        VehicleAgent::new(&s, 0).linear_state(&mut leader);
        assert!(leader.is_empty());
    }
}
