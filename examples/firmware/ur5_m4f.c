/* ur5_m4f.c: a bare-metal 1 kHz impedance loop for the UR5 on a Cortex-M4F, no C library.
 *
 * tick() is the controller's fixed-rate step: it reads the arm's state, calls the
 * generated stateful step ur5_nonlinear_step (specs/ur5_nonlinear.yaml: its quartic
 * spring scaled by the command k_scale, an energy tank, a 1000 N*m/s torque-rate limit, a
 * 50 ms command filter; docs/conventions.md, "The stateful step") with the k_scale of the
 * schedule below, and applies the torque, held until the next tick. On a board it is
 * called from SysTick_Handler every millisecond (docs/firmware.md, "A bare-metal loop");
 * here the arm is simulated, so "reading the state" reads the plant below and "applying
 * the torque" advances it by one period: the generated ur5_nonlinear_forward_dynamics,
 * integrated by RK4 in SUBSTEPS steps. run() stands in for the timer: it calls tick()
 * TICKS times, 1 s of simulated time.
 *
 * Scenario: the arm starts at rest at Q_START; the desired pose X0 is the start pose moved
 * by OFFSET (54 mm) and turned by 0.1 rad about the base z axis, so the impedance pulls
 * the arm to it. k_scale is requested at 1 (the default), at STIFF from tick STIFF_FROM
 * (while the arm is still on its way: the tank pays for the spring's new energy, and
 * limits the change where it cannot) and at 1 again from tick STIFF_TO (the energy the
 * softer spring releases goes into the tank). Every TRACE_EVERY ticks the end-point
 * X = L(q) is recorded in loop_trace and the tank and the applied k_scale (read from the
 * step's state) in loop_tank and loop_k; every tick's statuses in loop_law_status and
 * loop_plant_status.
 *
 * Built against ur5_nonlinear with a momentum observer (stages.observer, as make firmware's
 * second run compiles it: the header then defines UR5_NONLINEAR_STATE_OBSERVER_R), the loop
 * also pushes the tool with F_PUSH from tick PUSH_FROM to PUSH_TO, a wrench the step does
 * not sense (its f_int stays zero: no force sensor) and estimates as f_ext; loop_f_ext and
 * loop_f_env record the estimate and the wrench the plant got at the trace ticks.
 *
 * The same file builds for the host in double precision: with -DLOOP_DOUBLE, `real` is
 * double and the include path must name the double build of ur5_nonlinear.h
 * (generated/ur5_nonlinear); without it `real` is float and the include path names a
 * single-precision build (impgen compile specs/ur5_nonlinear.yaml --precision single). A
 * mismatch does not compile. Nothing here needs libc or libm: no printf, no math
 * functions, no memcpy.
 */
#include "ur5_nonlinear.h"

#ifdef LOOP_DOUBLE
typedef double real;
#define R(x) x
#else
typedef float real;
#define R(x) x##f /* a float literal: no promotion to double anywhere */
#endif

#define N UR5_NONLINEAR_N      /* joints */
#define NX UR5_NONLINEAR_NX0   /* pose: position (x, y, z), quaternion (w, x, y, z) */
#define STATE UR5_NONLINEAR_STATE_SIZE /* the step's state, reals */
#define RATE_HZ 1000 /* tick rate */
#define TICKS 1000   /* run(): 1 s */
#define SUBSTEPS 4   /* RK4 steps of the simulated plant per tick */
#define TRACE_EVERY 10
#define TRACE_LEN (TICKS / TRACE_EVERY + 1) /* the start, then every 10th tick */
#define H (R(1.0) / (real)(RATE_HZ * SUBSTEPS)) /* plant step, s */
#define STIFF_FROM 20  /* ticks: k_scale requested at STIFF from 20 ms ... */
#define STIFF_TO 600   /* ... to 0.6 s, at 1 before and after */
#define STIFF R(2.0)   /* the command's max (specs/ur5_nonlinear.yaml) */

/* start at rest here (rad): elbow up, wrist down, well away from the singularities */
static const real Q_START[N] = {R(0.3), -R(1.3), R(1.6), -R(1.9), -R(1.5708), R(0.2)};
/* X0 = the start pose moved by OFFSET (m, base frame) and turned by TURN, the unit
 * quaternion (cos 0.05, 0, 0, sin 0.05) of 0.1 rad about the base z axis */
static const real OFFSET[3] = {R(0.03), -R(0.02), R(0.04)};
static const real TURN[4] = {R(0.99875026039496624), R(0.0), R(0.0), R(0.049979169270678331)};
static const real V0[N] = {R(0.0)};    /* desired end-point velocity: rest */
static const real F_INT[N] = {R(0.0)}; /* no contact, no force sensor */
static const real DT = R(1.0) / (real)RATE_HZ; /* s, the time since the last tick */

#ifdef UR5_NONLINEAR_STATE_OBSERVER_R /* the build with the momentum observer */
#define OBSERVER 1
#define PUSH_FROM 650 /* ticks: the push from 0.65 s ... */
#define PUSH_TO 900   /* ... to 0.9 s, 12.5 time constants of K_O = 50 /s */
/* N (base frame), then N*m: a push on the tool point */
static const real F_PUSH[N] = {R(10.0), -R(8.0), R(12.0), R(0.0), R(0.0), R(0.0)};
#endif

/* The example's state (the generated functions keep none). External, so that the
 * compiler keeps every store and the emulator or a debugger finds them by name. */
real loop_plant[2 * N];             /* the simulated arm: q (rad), qd (rad/s) */
real loop_x0[NX];                   /* desired pose */
real loop_state[STATE];             /* the step's state: step_init's, then each tick's */
real loop_trace[TRACE_LEN][NX];     /* end-point pose at ticks 0, 10, 20, ... */
real loop_tank[TRACE_LEN];          /* the tank T (J) at the same ticks */
real loop_k[TRACE_LEN];             /* k_scale the step applied, at the same ticks */
int loop_law_status[TICKS];         /* ur5_nonlinear_step's status, per tick */
int loop_plant_status[TICKS];       /* the plant's first non-OK status in the tick, or OK */
int loop_ticks;                     /* ticks done */
#ifdef OBSERVER
real loop_f_ext[TRACE_LEN][N];      /* the step's f_ext at the trace ticks */
real loop_f_env[TRACE_LEN][N];      /* the wrench on the tool over the tick before them */
#endif
static const real *loop_env = F_INT; /* the wrench on the simulated tool this tick */

int loop_init(void);
void tick(void);
int run(void);

static void keep_first(int *status, int next) {
  if (*status == UR5_NONLINEAR_OK) *status = next;
}

/* plant state derivative, s = (q, qd) */
static int plant_rate(const real *s, const real *tau, real *ds) {
  int i;
  for (i = 0; i < N; ++i) ds[i] = s[N + i];
  return ur5_nonlinear_forward_dynamics(s, s + N, tau, loop_env, ds + N);
}

/* one RK4 step of length H with tau held */
static int plant_step(real *s, const real *tau) {
  real k1[2 * N], k2[2 * N], k3[2 * N], k4[2 * N], tmp[2 * N];
  int i, status = UR5_NONLINEAR_OK;
  keep_first(&status, plant_rate(s, tau, k1));
  for (i = 0; i < 2 * N; ++i) tmp[i] = s[i] + R(0.5) * H * k1[i];
  keep_first(&status, plant_rate(tmp, tau, k2));
  for (i = 0; i < 2 * N; ++i) tmp[i] = s[i] + R(0.5) * H * k2[i];
  keep_first(&status, plant_rate(tmp, tau, k3));
  for (i = 0; i < 2 * N; ++i) tmp[i] = s[i] + H * k3[i];
  keep_first(&status, plant_rate(tmp, tau, k4));
  for (i = 0; i < 2 * N; ++i)
    s[i] += H / R(6.0) * (k1[i] + R(2.0) * k2[i] + R(2.0) * k3[i] + k4[i]);
  return status;
}

static int record(int entry) {
  real v[N];
#ifdef OBSERVER
  int i;
  for (i = 0; i < N; ++i) {
    loop_f_ext[entry][i] = loop_state[UR5_NONLINEAR_STATE_OBSERVER_F + i];
    loop_f_env[entry][i] = loop_env[i];
  }
#endif
  loop_tank[entry] = loop_state[UR5_NONLINEAR_STATE_TANK_ENERGY];
  loop_k[entry] = loop_state[UR5_NONLINEAR_STATE_C];
  return ur5_nonlinear_endpoint(loop_plant, loop_plant + N, loop_trace[entry], v);
}

/* Put the arm at rest at Q_START, the step's state up from there (ur5_nonlinear_step_init)
 * and X0 at its offset; returns the first non-OK status of step_init and the endpoint. */
int loop_init(void) {
  const real *p, *a, *b;
  real *c;
  int i, status;
  for (i = 0; i < N; ++i) {
    loop_plant[i] = Q_START[i];
    loop_plant[N + i] = R(0.0);
  }
  loop_ticks = 0;
  loop_env = F_INT;
  status = ur5_nonlinear_step_init(loop_plant, loop_state);
  keep_first(&status, record(0));
  p = loop_trace[0];
  for (i = 0; i < 3; ++i) loop_x0[i] = p[i] + OFFSET[i];
  a = TURN, b = p + 3, c = loop_x0 + 3; /* c = a (x) b, Hamilton product: R0 = Rz(0.1).R */
  c[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
  c[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
  c[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
  c[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
  return status;
}

/* The 1 kHz step (SysTick_Handler's body on a board). */
void tick(void) {
  real tau[N];
  real k_scale = (loop_ticks >= STIFF_FROM && loop_ticks < STIFF_TO) ? STIFF : R(1.0);
  int j, status = UR5_NONLINEAR_OK, k = loop_ticks;
#ifdef OBSERVER
  real tau_ext[N], f_ext[N]; /* the observer's estimates (also in the state) */
#endif
  if (k == TICKS) return; /* the record is full: 1 s simulated */
  /* the controller: read the state, compute the torque (the step updates its state) */
#ifdef OBSERVER
  loop_law_status[k] = ur5_nonlinear_step(loop_state, &DT, loop_plant, loop_plant + N,
                                          loop_x0, V0, F_INT, &k_scale, tau, tau_ext, f_ext);
  loop_env = (k >= PUSH_FROM && k < PUSH_TO) ? F_PUSH : F_INT;
#else
  loop_law_status[k] = ur5_nonlinear_step(loop_state, &DT, loop_plant, loop_plant + N,
                                          loop_x0, V0, F_INT, &k_scale, tau);
#endif
  /* the simulated world: the torque acts for one period */
  for (j = 0; j < SUBSTEPS; ++j) keep_first(&status, plant_step(loop_plant, tau));
  loop_ticks = k + 1;
  if (loop_ticks % TRACE_EVERY == 0) keep_first(&status, record(loop_ticks / TRACE_EVERY));
  loop_plant_status[k] = status;
}

/* A status that returned the law's torque: OK, or the tank or the rate limit at work. */
static int delivered(int status) {
  return status == UR5_NONLINEAR_OK || status == UR5_NONLINEAR_TANK_LIMITED ||
         status == UR5_NONLINEAR_RATE_LIMITED;
}

/* 1 s of the loop from the start: loop_init, then TICKS ticks (what the timer would call).
 * Returns the number of ticks with a fault (a step status other than OK, TANK_LIMITED and
 * RATE_LIMITED, or a plant status other than OK), plus one if loop_init failed. */
int run(void) {
  int k, bad = loop_init() != UR5_NONLINEAR_OK;
  for (k = 0; k < TICKS; ++k) tick();
  for (k = 0; k < TICKS; ++k)
    bad += !delivered(loop_law_status[k]) || loop_plant_status[k] != UR5_NONLINEAR_OK;
  return bad;
}
