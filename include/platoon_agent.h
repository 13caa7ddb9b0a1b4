// @generated from the Rust types by platoon-model's `layout` module: do not edit.
// Regenerate with `PLATOON_REGENERATE=1 cargo test -p platoon-model layouts`.
// The agent protocol, version 1: docs/AGENT-PROTOCOL.md.
// A vehicle's step with it: examples/c/step.c (cc -std=c11 -Wall -Wextra -Werror).
#ifndef PLATOON_AGENT_H
#define PLATOON_AGENT_H

#include <stddef.h>
#include <stdint.h>

#define PLATOON_PROTOCOL_VERSION 1

/* iceoryx2 type name of platoon_RelativePose: */
#define PLATOON_RELATIVEPOSE_TYPE_NAME "platoon.RelativePose.v1"
typedef struct platoon_RelativePose {
    double x; /* offset 0 */
    double y; /* offset 8 */
    double theta; /* offset 16 */
} platoon_RelativePose;
_Static_assert(sizeof(platoon_RelativePose) == 24, "platoon_RelativePose: 24 bytes");
_Static_assert(_Alignof(platoon_RelativePose) == 8, "platoon_RelativePose: aligned to 8");
_Static_assert(offsetof(platoon_RelativePose, x) == 0, "platoon_RelativePose.x at 0");
_Static_assert(offsetof(platoon_RelativePose, y) == 8, "platoon_RelativePose.y at 8");
_Static_assert(offsetof(platoon_RelativePose, theta) == 16, "platoon_RelativePose.theta at 16");

/* iceoryx2 type name of platoon_SensorSample: */
#define PLATOON_SENSORSAMPLE_TYPE_NAME "platoon.SensorSample.v1"
typedef struct platoon_SensorSample {
    uint64_t step; /* offset 0 */
    uint32_t vehicle; /* offset 8 */
    uint8_t has_predecessor; /* offset 12 */
    uint8_t phase; /* offset 13 */
    uint8_t _reserved[2]; /* offset 14 */
    platoon_RelativePose predecessor; /* offset 16 */
    double v; /* offset 40 */
    double omega; /* offset 48 */
} platoon_SensorSample;
_Static_assert(sizeof(platoon_SensorSample) == 56, "platoon_SensorSample: 56 bytes");
_Static_assert(_Alignof(platoon_SensorSample) == 8, "platoon_SensorSample: aligned to 8");
_Static_assert(offsetof(platoon_SensorSample, step) == 0, "platoon_SensorSample.step at 0");
_Static_assert(offsetof(platoon_SensorSample, vehicle) == 8, "platoon_SensorSample.vehicle at 8");
_Static_assert(offsetof(platoon_SensorSample, has_predecessor) == 12, "platoon_SensorSample.has_predecessor at 12");
_Static_assert(offsetof(platoon_SensorSample, phase) == 13, "platoon_SensorSample.phase at 13");
_Static_assert(offsetof(platoon_SensorSample, _reserved) == 14, "platoon_SensorSample._reserved at 14");
_Static_assert(offsetof(platoon_SensorSample, predecessor) == 16, "platoon_SensorSample.predecessor at 16");
_Static_assert(offsetof(platoon_SensorSample, v) == 40, "platoon_SensorSample.v at 40");
_Static_assert(offsetof(platoon_SensorSample, omega) == 48, "platoon_SensorSample.omega at 48");

/* iceoryx2 type name of platoon_Beacon: */
#define PLATOON_BEACON_TYPE_NAME "platoon.Beacon.v1"
typedef struct platoon_Beacon {
    uint64_t step; /* offset 0 */
    uint32_t vehicle; /* offset 8 */
    uint8_t announce; /* offset 12 */
    uint8_t coupled_law; /* offset 13 */
    uint8_t _reserved[2]; /* offset 14 */
    double v; /* offset 16 */
    double omega; /* offset 24 */
    double e_x; /* offset 32 */
    double e_y; /* offset 40 */
    double e_theta; /* offset 48 */
} platoon_Beacon;
_Static_assert(sizeof(platoon_Beacon) == 56, "platoon_Beacon: 56 bytes");
_Static_assert(_Alignof(platoon_Beacon) == 8, "platoon_Beacon: aligned to 8");
_Static_assert(offsetof(platoon_Beacon, step) == 0, "platoon_Beacon.step at 0");
_Static_assert(offsetof(platoon_Beacon, vehicle) == 8, "platoon_Beacon.vehicle at 8");
_Static_assert(offsetof(platoon_Beacon, announce) == 12, "platoon_Beacon.announce at 12");
_Static_assert(offsetof(platoon_Beacon, coupled_law) == 13, "platoon_Beacon.coupled_law at 13");
_Static_assert(offsetof(platoon_Beacon, _reserved) == 14, "platoon_Beacon._reserved at 14");
_Static_assert(offsetof(platoon_Beacon, v) == 16, "platoon_Beacon.v at 16");
_Static_assert(offsetof(platoon_Beacon, omega) == 24, "platoon_Beacon.omega at 24");
_Static_assert(offsetof(platoon_Beacon, e_x) == 32, "platoon_Beacon.e_x at 32");
_Static_assert(offsetof(platoon_Beacon, e_y) == 40, "platoon_Beacon.e_y at 40");
_Static_assert(offsetof(platoon_Beacon, e_theta) == 48, "platoon_Beacon.e_theta at 48");

/* iceoryx2 type name of platoon_Control: */
#define PLATOON_CONTROL_TYPE_NAME "platoon.Control.v1"
typedef struct platoon_Control {
    uint64_t step; /* offset 0 */
    uint32_t vehicle; /* offset 8 */
    uint32_t _reserved; /* offset 12 */
    double u; /* offset 16 */
    double omega; /* offset 24 */
    double omega_dot; /* offset 32 */
} platoon_Control;
_Static_assert(sizeof(platoon_Control) == 40, "platoon_Control: 40 bytes");
_Static_assert(_Alignof(platoon_Control) == 8, "platoon_Control: aligned to 8");
_Static_assert(offsetof(platoon_Control, step) == 0, "platoon_Control.step at 0");
_Static_assert(offsetof(platoon_Control, vehicle) == 8, "platoon_Control.vehicle at 8");
_Static_assert(offsetof(platoon_Control, _reserved) == 12, "platoon_Control._reserved at 12");
_Static_assert(offsetof(platoon_Control, u) == 16, "platoon_Control.u at 16");
_Static_assert(offsetof(platoon_Control, omega) == 24, "platoon_Control.omega at 24");
_Static_assert(offsetof(platoon_Control, omega_dot) == 32, "platoon_Control.omega_dot at 32");

/* iceoryx2 type name of platoon_ControlMsg: */
#define PLATOON_CONTROLMSG_TYPE_NAME "platoon.ControlMsg.v1"
typedef struct platoon_ControlMsg {
    uint8_t phase; /* offset 0 */
    uint8_t _reserved; /* offset 1 */
    uint16_t protocol; /* offset 2 */
    uint8_t _reserved2[4]; /* offset 4 */
    platoon_Control control; /* offset 8 */
} platoon_ControlMsg;
_Static_assert(sizeof(platoon_ControlMsg) == 48, "platoon_ControlMsg: 48 bytes");
_Static_assert(_Alignof(platoon_ControlMsg) == 8, "platoon_ControlMsg: aligned to 8");
_Static_assert(offsetof(platoon_ControlMsg, phase) == 0, "platoon_ControlMsg.phase at 0");
_Static_assert(offsetof(platoon_ControlMsg, _reserved) == 1, "platoon_ControlMsg._reserved at 1");
_Static_assert(offsetof(platoon_ControlMsg, protocol) == 2, "platoon_ControlMsg.protocol at 2");
_Static_assert(offsetof(platoon_ControlMsg, _reserved2) == 4, "platoon_ControlMsg._reserved2 at 4");
_Static_assert(offsetof(platoon_ControlMsg, control) == 8, "platoon_ControlMsg.control at 8");

/* iceoryx2 type name of platoon_ObserverTelemetry: */
#define PLATOON_OBSERVERTELEMETRY_TYPE_NAME "platoon.ObserverTelemetry.v1"
typedef struct platoon_ObserverTelemetry {
    uint64_t step; /* offset 0 */
    uint32_t vehicle; /* offset 8 */
    uint32_t coupled; /* offset 12 */
    double e_bar[3]; /* offset 16 */
    double gamma[3]; /* offset 40 */
    double delta_hat[3]; /* offset 64 */
    double gamma_hat[3]; /* offset 88 */
    double s[3]; /* offset 112 */
    double s_bar[3]; /* offset 136 */
    double v_pse; /* offset 160 */
    double theta_pse; /* offset 168 */
    double kappa; /* offset 176 */
    double alpha; /* offset 184 */
    double alpha_dot; /* offset 192 */
    double q_coupling; /* offset 200 */
    int32_t pred_beacon_age; /* offset 208 */
    int32_t rear_beacon_age; /* offset 212 */
    uint32_t modes; /* offset 216 */
    uint32_t skipped_steps; /* offset 220 */
} platoon_ObserverTelemetry;
_Static_assert(sizeof(platoon_ObserverTelemetry) == 224, "platoon_ObserverTelemetry: 224 bytes");
_Static_assert(_Alignof(platoon_ObserverTelemetry) == 8, "platoon_ObserverTelemetry: aligned to 8");
_Static_assert(offsetof(platoon_ObserverTelemetry, step) == 0, "platoon_ObserverTelemetry.step at 0");
_Static_assert(offsetof(platoon_ObserverTelemetry, vehicle) == 8, "platoon_ObserverTelemetry.vehicle at 8");
_Static_assert(offsetof(platoon_ObserverTelemetry, coupled) == 12, "platoon_ObserverTelemetry.coupled at 12");
_Static_assert(offsetof(platoon_ObserverTelemetry, e_bar) == 16, "platoon_ObserverTelemetry.e_bar at 16");
_Static_assert(offsetof(platoon_ObserverTelemetry, gamma) == 40, "platoon_ObserverTelemetry.gamma at 40");
_Static_assert(offsetof(platoon_ObserverTelemetry, delta_hat) == 64, "platoon_ObserverTelemetry.delta_hat at 64");
_Static_assert(offsetof(platoon_ObserverTelemetry, gamma_hat) == 88, "platoon_ObserverTelemetry.gamma_hat at 88");
_Static_assert(offsetof(platoon_ObserverTelemetry, s) == 112, "platoon_ObserverTelemetry.s at 112");
_Static_assert(offsetof(platoon_ObserverTelemetry, s_bar) == 136, "platoon_ObserverTelemetry.s_bar at 136");
_Static_assert(offsetof(platoon_ObserverTelemetry, v_pse) == 160, "platoon_ObserverTelemetry.v_pse at 160");
_Static_assert(offsetof(platoon_ObserverTelemetry, theta_pse) == 168, "platoon_ObserverTelemetry.theta_pse at 168");
_Static_assert(offsetof(platoon_ObserverTelemetry, kappa) == 176, "platoon_ObserverTelemetry.kappa at 176");
_Static_assert(offsetof(platoon_ObserverTelemetry, alpha) == 184, "platoon_ObserverTelemetry.alpha at 184");
_Static_assert(offsetof(platoon_ObserverTelemetry, alpha_dot) == 192, "platoon_ObserverTelemetry.alpha_dot at 192");
_Static_assert(offsetof(platoon_ObserverTelemetry, q_coupling) == 200, "platoon_ObserverTelemetry.q_coupling at 200");
_Static_assert(offsetof(platoon_ObserverTelemetry, pred_beacon_age) == 208, "platoon_ObserverTelemetry.pred_beacon_age at 208");
_Static_assert(offsetof(platoon_ObserverTelemetry, rear_beacon_age) == 212, "platoon_ObserverTelemetry.rear_beacon_age at 212");
_Static_assert(offsetof(platoon_ObserverTelemetry, modes) == 216, "platoon_ObserverTelemetry.modes at 216");
_Static_assert(offsetof(platoon_ObserverTelemetry, skipped_steps) == 220, "platoon_ObserverTelemetry.skipped_steps at 220");

/* iceoryx2 type name of platoon_AgentRecord: */
#define PLATOON_AGENTRECORD_TYPE_NAME "platoon.AgentRecord.v1"
typedef struct platoon_AgentRecord {
    uint64_t seq; /* offset 0 */
    uint64_t step; /* offset 8 */
    uint32_t vehicle; /* offset 16 */
    uint8_t phase; /* offset 20 */
    uint8_t has_telemetry; /* offset 21 */
    uint8_t _reserved[2]; /* offset 22 */
    platoon_Control control; /* offset 24 */
    platoon_Beacon beacon; /* offset 64 */
    platoon_ObserverTelemetry telemetry; /* offset 120 */
} platoon_AgentRecord;
_Static_assert(sizeof(platoon_AgentRecord) == 344, "platoon_AgentRecord: 344 bytes");
_Static_assert(_Alignof(platoon_AgentRecord) == 8, "platoon_AgentRecord: aligned to 8");
_Static_assert(offsetof(platoon_AgentRecord, seq) == 0, "platoon_AgentRecord.seq at 0");
_Static_assert(offsetof(platoon_AgentRecord, step) == 8, "platoon_AgentRecord.step at 8");
_Static_assert(offsetof(platoon_AgentRecord, vehicle) == 16, "platoon_AgentRecord.vehicle at 16");
_Static_assert(offsetof(platoon_AgentRecord, phase) == 20, "platoon_AgentRecord.phase at 20");
_Static_assert(offsetof(platoon_AgentRecord, has_telemetry) == 21, "platoon_AgentRecord.has_telemetry at 21");
_Static_assert(offsetof(platoon_AgentRecord, _reserved) == 22, "platoon_AgentRecord._reserved at 22");
_Static_assert(offsetof(platoon_AgentRecord, control) == 24, "platoon_AgentRecord.control at 24");
_Static_assert(offsetof(platoon_AgentRecord, beacon) == 64, "platoon_AgentRecord.beacon at 64");
_Static_assert(offsetof(platoon_AgentRecord, telemetry) == 120, "platoon_AgentRecord.telemetry at 120");

#endif /* PLATOON_AGENT_H */
