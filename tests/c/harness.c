/* The C harness: links finken-core's static library through include/finken.h and checks the
 * same hand-computed values as the Rust tests. Built and run by `make test` (scripts/c-harness.sh). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "finken.h"

static int failures = 0;
static int checks = 0;

static void check_near(const char *what, double got, double want, double tol) {
    checks++;
    if (!(fabs(got - want) <= tol)) {
        failures++;
        printf("FAIL %s: got %.6f, want %.6f (tolerance %g)\n", what, got, want, tol);
    }
}

static void check_true(const char *what, int ok) {
    checks++;
    if (!ok) {
        failures++;
        printf("FAIL %s\n", what);
    }
}

#define DEG(rad) ((rad) * 180.0 / 3.14159265358979323846)

int main(void) {
    /* The paper's repulsion at |D| = 1.5 m, b = 4, c = 1.5: 4 x 1.5 x e^-1 = 2.2073 */
    check_near("paper repulsion", finken_paper_axis(0.0f, 4.0f, 1.5f, 3.0f, 3.0f, 1.5f), 2.2073, 1e-4);

    /* A wall in front pitches the paper behaviour nose-up (fly backwards). */
    FinkenPaperParams pp = finken_paper_default_params();
    FinkenPaperRepulsion paper;
    check_true("paper init", finken_paper_init(&paper, &pp) == FINKEN_STATUS_OK);
    float front_wall[4] = {0.5f, 3.0f, 3.0f, 3.0f};
    FinkenAttitude a = finken_paper_step(&paper, front_wall);
    check_true("paper: wall in front pitches up", a.pitch > 0.0f && a.roll == 0.0f);

    /* Wall-Avoid: a 0.1 m step of x settles at Kp x = 0.365 degrees; clamp at 15. */
    FinkenWallAvoidParams wp = finken_wall_avoid_default_params();
    FinkenWallAvoid wa;
    check_true("wall avoid init", finken_wall_avoid_init(&wa, &wp) == FINKEN_STATUS_OK);
    float step[4] = {1.1f, 1.2f, 1.2f, 1.2f};
    FinkenAttitude level = {0.0f, 0.0f};
    for (int k = 0; k < 50; k++) a = finken_wall_avoid_step(&wa, step, level, false);
    check_near("wall avoid steady state (deg)", DEG(a.pitch), 0.365, 1e-3);
    FinkenWallAvoid wb;
    finken_wall_avoid_init(&wb, &wp);
    float close[4] = {0.2f, 3.0f, 3.0f, 3.0f};
    a = finken_wall_avoid_step(&wb, close, level, false);
    check_near("wall avoid clamp (deg)", DEG(a.pitch), 15.0, 1e-3);
    FinkenAttitude pilot = {0.05f, -0.07f};
    a = finken_wall_avoid_step(&wb, close, pilot, true);
    check_near("bypass roll", a.roll, 0.05, 1e-6);
    check_near("bypass pitch", a.pitch, -0.07, 1e-6);
    FinkenWallAvoidParams bad = wp;
    bad.t1 = -1.0f;
    check_true("bad params refused", finken_wall_avoid_init(&wb, &bad) == FINKEN_STATUS_ERR_PARAM);
    check_true("null refused", finken_wall_avoid_init(NULL, &wp) == FINKEN_STATUS_ERR_NULL);

    /* Height: clamped thrust; NaN measurement gives a finite thrust. */
    FinkenHeightGains g = finken_height_gains_finken3();
    FinkenHeightController h;
    check_true("height init", finken_height_init(&h, &g, 1.0f / 30.0f) == FINKEN_STATUS_OK);
    float t = finken_height_step(&h, 0.6f, 0.6f);
    check_near("height at set-point", t, 0.335, 1e-6);
    t = finken_height_step(&h, 0.6f, NAN);
    check_true("height NaN input is finite and clamped", isfinite(t) && t >= 0.25f && t <= 1.0f);

    /* Firmware filter: (300 + 300 + 100) / 3 = 233 cm; a failed fetch reads 20 cm. */
    FinkenFirmwareSonarFilter f;
    finken_firmware_filter_init(&f);
    check_near("filter 233 cm", finken_firmware_filter_push(&f, FINKEN_SONAR_FRONT, 1.0f), 2.33, 1e-6);
    finken_firmware_filter_push(&f, FINKEN_SONAR_FRONT, 0.999f);
    check_near("filter failed fetch", finken_firmware_filter_push(&f, FINKEN_SONAR_FRONT, 0.0f), 0.73, 1e-6);
    float xy[2];
    check_true("differences", finken_firmware_filter_differences(&f, xy) == FINKEN_STATUS_OK);
    /* x = min(back 300, 120) - min(front 73, 120) = 47 cm */
    check_near("difference x", xy[0], 0.47, 1e-6);

    /* Consistency check and Kalman gate: a single 1 m outlier in a steady 2 m signal. */
    FinkenConsistencyCheck cc;
    finken_consistency_init(&cc, 0.05f, 3.0f);
    for (int k = 0; k < 5; k++) finken_consistency_push(&cc, 2.0f);
    check_near("consistency drops outlier", finken_consistency_push(&cc, 1.0f), 2.0, 1e-6);
    FinkenKalmanParams kp = finken_kalman_default_params();
    FinkenSonarKalman kf;
    finken_kalman_init(&kf, &kp);
    for (int k = 0; k < 20; k++) finken_kalman_push(&kf, 2.0f, 0.2f, NULL);
    FinkenKalmanOutcome outcome;
    float est = finken_kalman_push(&kf, 1.0f, 0.2f, &outcome);
    check_true("kalman rejects outlier", outcome == FINKEN_KALMAN_OUTCOME_REJECTED);
    check_near("kalman estimate held", est, 2.0, 1e-3);

    /* Schedules: the firmware fires left, front, right, back; 200 ms per sonar. */
    FinkenFiringSchedule rr = finken_schedule_firmware_20hz();
    FinkenSonarScheduler s;
    check_true("scheduler init", finken_scheduler_init(&s, &rr, 0, 0, 0) == FINKEN_STATUS_OK);
    FinkenPing p[5];
    for (int k = 0; k < 5; k++) finken_scheduler_next(&s, &p[k]);
    check_true("first ping is the left sonar", p[0].sonar == FINKEN_SONAR_LEFT);
    check_true("second ping is the front sonar", p[1].sonar == FINKEN_SONAR_FRONT);
    check_near("sonar period (us)", (double)(p[4].fire_us - p[0].fire_us), 200000.0, 0.0);
    check_near("latch delay (us)", (double)(p[1].latch_us - p[1].fire_us), 100000.0, 0.0);
    FinkenFiringSchedule lat = finken_schedule_lattice(50000, 20000);
    check_true("lattice that cannot fit refused", finken_scheduler_init(&s, &lat, 0, 0, 0) == FINKEN_STATUS_ERR_PARAM);
    FinkenFiringSchedule cum = finken_schedule_cumulative(50000, 50000);
    finken_scheduler_init(&s, &cum, 3, 7, 0);
    int ok = 1;
    FinkenPing prev, cur;
    finken_scheduler_next(&s, &prev);
    for (int k = 0; k < 1000; k++) {
        finken_scheduler_next(&s, &cur);
        uint64_t gap = cur.fire_us - prev.fire_us;
        ok &= gap >= 50000 && gap <= 100000 && cur.fire_us >= prev.slot_end_us;
        prev = cur;
    }
    check_true("cumulative jitter bounds and slots", ok);

    /* IR table: 2623 counts = 0.21467 m (flight log: 0.215 m). Battery at 12.1 V: 1.049967 */
    check_near("IR 2623 counts", finken_ir_adc_to_metres(2623.0f), 0.21467, 1e-4);
    check_near("battery factor", finken_battery_compensate(0.5f, 12.1f), 0.5 * 1.049967, 1e-6);

    printf("%d passed, %d failed\n", checks - failures, failures);
    return failures == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
