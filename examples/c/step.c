/* One step of a vehicle in C, with the generated header include/platoon_agent.h: the Control
 * and the Beacon of a step, made from its SensorSample. The messaging (iceoryx2's C API: the
 * services, the order of publication) is docs/AGENT-PROTOCOL.md's; it is left out here.
 *
 *     cc -std=c11 -Wall -Wextra -Werror -I include examples/c/step.c -o step && ./step
 *
 * platoon-model's layout tests build and run it so. The payloads are made with designated
 * initialisers: a misspelled field does not compile, and every field not named (the reserved
 * ones among them) is zero. A command that is not finite is caught where it is made. */

#include <math.h>
#include <stdio.h>

#include "platoon_agent.h"

/* A proportional law on the predecessor's pose in the own body frame (an illustration). */
static platoon_Control control_of(const platoon_SensorSample *s, double gap) {
    const platoon_RelativePose *p = &s->predecessor;
    return (platoon_Control){
        .step = s->step,
        .vehicle = s->vehicle,
        .u = 2.0 * (p->x - gap),
        .omega = 1.5 * p->y + 2.0 * p->theta,
    };
}

/* The beacon of the step: own odometry, the commanded omega, the errors of the law. */
static platoon_Beacon beacon_of(const platoon_SensorSample *s, const platoon_Control *c,
                                double gap) {
    return (platoon_Beacon){
        .step = s->step,
        .vehicle = s->vehicle,
        .v = s->v,
        .omega = c->omega,
        .e_x = s->predecessor.x - gap,
        .e_y = s->predecessor.y,
        .e_theta = s->predecessor.theta,
    };
}

/* 0, or 1 with the field that is not finite on stderr. */
static int check(const platoon_Control *c) {
    const char *field = !isfinite(c->u) ? "u" : !isfinite(c->omega) ? "omega" : NULL;
    if (field != NULL) {
        fprintf(stderr, "vehicle %u, step %llu: Control.%s is not finite\n",
                (unsigned)c->vehicle, (unsigned long long)c->step, field);
        return 1;
    }
    return 0;
}

int main(void) {
    const platoon_SensorSample s = {
        .step = 7,
        .vehicle = 3,
        .has_predecessor = 1,
        .phase = 0, /* Control */
        .predecessor = {.x = 1.5, .y = 0.1, .theta = -0.05},
        .v = 1.0,
        .omega = 0.0,
    };
    const platoon_Control c = control_of(&s, 1.0);
    const platoon_Beacon b = beacon_of(&s, &c, 1.0);
    if (check(&c) != 0) {
        return 1;
    }
    printf("%s step %llu vehicle %u u %.3f omega %.3f\n", PLATOON_CONTROL_TYPE_NAME,
           (unsigned long long)c.step, (unsigned)c.vehicle, c.u, c.omega);
    printf("%s step %llu vehicle %u v %.3f e_x %.3f\n", PLATOON_BEACON_TYPE_NAME,
           (unsigned long long)b.step, (unsigned)b.vehicle, b.v, b.e_x);
    const platoon_Control bad = {.step = 8, .vehicle = 3, .u = NAN};
    return check(&bad) == 1 ? 0 : 1;
}
