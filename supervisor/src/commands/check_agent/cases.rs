//! The closed-loop cases of `check-agent`: the scenario of each run, made from the one the
//! program is checked in (its `[[agents]]` already name the program).

use crate::args::{add_fault_specs, FaultSpecError};
use platoon_model::{ControllerKind, Scenario, ScenarioError};

/// One run of the checks.
#[derive(Debug, Clone)]
pub(super) struct Case {
    /// The name of its closed-loop check.
    pub name: &'static str,
    pub scenario: Scenario,
}

/// Beacons lost with this probability per link in the loss case.
const LOSS: f64 = 0.3;

/// The cases, in the order they run: the first is the paper's scenario among the paper's
/// vehicles, so a program that cannot join fails there first.
///
/// - the paper's curves (the leader's yaw accelerations of (40)) among `proposed` neighbours;
/// - a straight road (no yaw acceleration) among `proposed` neighbours;
/// - the curves among `follow` neighbours (no coupling (8) around it);
/// - the curves with 30 % of the beacons lost on every link of the vehicle and its two
///   neighbours from 1 s on (`v2v` faults: sent by vehicle - 1, the vehicle and vehicle + 1);
/// - the curves with those beacons one step late (`delay_steps = 1`).
pub(super) fn cases(checked: &Scenario, vehicle: usize) -> Result<Vec<Case>, ScenarioError> {
    let with = |kind: ControllerKind| {
        let mut s = checked.clone();
        s.controller.kind = kind;
        s
    };
    let curves = with(ControllerKind::Proposed);
    let mut straight = with(ControllerKind::Proposed);
    straight.leader.yaw_acceleration.clear();
    let follow = with(ControllerKind::Follow);
    let links = |extra: &str| -> Result<Scenario, ScenarioError> {
        let mut s = with(ControllerKind::Proposed);
        let duration = s.time.duration;
        let start = if duration > 2.0 { 1.0 } else { duration / 4.0 };
        let n = s.platoon.followers;
        let specs: Vec<String> = (vehicle.saturating_sub(1)..=(vehicle + 1).min(n))
            .map(|v| format!("v2v:{v}@{start}+{},{extra}", duration - start))
            .collect();
        add_fault_specs(&mut s, &specs).map_err(|e| match e {
            FaultSpecError::Parse { spec, message } => ScenarioError::Override {
                origin: format!("check-agent: the fault `{}`", specs[spec]),
                message,
            },
            FaultSpecError::Invalid { key, message, .. } => ScenarioError::Invalid {
                origin: "check-agent: the scenario with the link faults".into(),
                key,
                message,
            },
        })?;
        Ok(s)
    };
    let loss = links(&format!("loss={LOSS}"))?;
    let late = links("delay_steps=1")?;
    Ok(vec![
        Case {
            name: "paper's curves, proposed neighbours",
            scenario: curves,
        },
        Case {
            name: "straight road, proposed neighbours",
            scenario: straight,
        },
        Case {
            name: "paper's curves, follow neighbours",
            scenario: follow,
        },
        Case {
            name: "V2V loss 30 % around it",
            scenario: loss,
        },
        Case {
            name: "V2V one step late around it",
            scenario: late,
        },
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use platoon_model::{FaultKind, ScenarioSource};

    #[test]
    fn the_link_cases_fault_the_links_of_the_vehicle_and_its_neighbours_only() {
        let s = Scenario::resolve_with(ScenarioSource::BuiltIn, &[]).unwrap();
        let c = cases(&s, 3).unwrap();
        assert_eq!(c.len(), 5);
        assert!(c[1].scenario.leader.yaw_acceleration.is_empty());
        assert!(!c[0].scenario.leader.yaw_acceleration.is_empty());
        assert_eq!(c[2].scenario.controller.kind, ControllerKind::Follow);
        for case in &c[3..] {
            let senders: Vec<usize> = case.scenario.faults.iter().map(|f| f.vehicle()).collect();
            assert_eq!(senders, [2, 3, 4], "{}", case.name);
            assert!(case
                .scenario
                .faults
                .iter()
                .all(|f| f.kind() == FaultKind::V2v));
        }
        // the leader has no vehicle ahead; the tail none behind
        let c = cases(&s, 0).unwrap();
        assert_eq!(c[3].scenario.faults.len(), 2);
        let c = cases(&s, 6).unwrap();
        assert_eq!(c[4].scenario.faults.len(), 2);
    }
}
