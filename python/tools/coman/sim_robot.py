"""A simulated robot on the robot channels: the reference implementation of the robot side of
the LCM bridge (docs/robot_contract.md).  `coman sim-robot --engine contact` publishes the
plant's sensor frame (joint_state_t on COMAN_ROBOT_SENSORS, then force_torque_t with the same
seq on COMAN_ROBOT_FT), waits for the voltage_command_t that answers it (its sensor_seq) on
COMAN_ROBOT_VOLTAGE, steps the plant one control period with those volts, and publishes the
next frame: in lockstep with `coman_daemon --hal robot --lockstep`, on simulated time, so a
run is as reproducible as the in-process simulator's.

A frame not answered within --resend seconds is published again (the daemon was not up yet,
or the command was lost); the daemon answers a repeated frame with the same command again.
The robot ends when no command has come for --exit-after seconds (the daemon has finished),
after --duration seconds of plant time, or on SIGINT/SIGTERM.

Engines are `coman.sim.make_plant` names (reduced, contact, and mujoco where that plant is
built).  The reduced plant switches its model with the controller's phase, which it takes
from the daemon's own records (COMAN_VOLTAGE gives the tick of each answered frame,
COMAN_WALK the phase of that tick); run the daemon with --switch-on schedule and
--cop-feedback off for it, as `--plant reduced` would choose, and for walking with the
frame checker's jump checks off (limits.max_link_acceleration and max_velocity_mismatch 0):
the model switch remaps the reported state, which a robot backend cannot know
(docs/robot_contract.md).  Exit status: 0 after the
daemon went quiet or --duration, 2 for bad input (an engine this build lacks included)."""
from __future__ import annotations

import signal
import sys
import time

from . import lcm_io
from .cli_types import existing_file, finite_float, nonnegative_int, positive_float
from .errors import InputError

HELP = "a simulated robot on the robot channels, in lockstep with coman_daemon --hal robot --lockstep"

ENGINES = ("contact", "reduced", "mujoco")
DRIVES = ("LA", "LK", "LH", "RH", "RK", "RA")
PHASES = ("DS", "LSS", "RSS")


def six(option: str):
    def parse(s: str):
        try:
            v = [float(x) for x in s.split(",")]
        except ValueError:
            raise InputError(f"{option}: expected 6 comma-separated numbers, got '{s}'") from None
        if len(v) != 6 or not all(abs(x) < float("inf") for x in v):
            raise InputError(f"{option}: expected 6 finite comma-separated numbers (LA LK LH RH RK RA), got '{s}'")
        return v
    return parse


def add_arguments(p):
    p.add_argument("--engine", choices=ENGINES, default="contact", help="the plant (default contact)")
    p.add_argument("--config", type=existing_file,
                   help="daemon configuration: LCM URL, channels, rate_hz, sim.initial_phase (default config/daemon.yaml)")
    p.add_argument("--robot-config", type=existing_file, help="robot model configuration (default config/coman.yaml)")
    p.add_argument("--lcm-url", help="LCM URL (default lcm.url of the configuration)")
    p.add_argument("--rate", type=positive_float, help="control rate, Hz (default rate_hz of the configuration)")
    p.add_argument("--trajectory", type=existing_file,
                   help="start at rest in this walking trajectory's first posture (as the daemon's sim HAL does)")
    p.add_argument("--q0", type=six("--q0"), help="start at rest in this posture, rad, drive order")
    p.add_argument("--phase", choices=PHASES, help="initial support phase (default sim.initial_phase)")
    p.add_argument("--push", action="append", default=[], metavar="M,T0,DT[,DX,DZ]",
                   help="push the upper body with M newtons from T0 for DT s (world direction, default +x)")
    p.add_argument("--sensor-noise", type=nonnegative_int, metavar="SEED", help="seeded sensor noise (docs/sim.md)")
    p.add_argument("--link-offset", type=six("--link-offset"), default=[0.0] * 6,
                   help="rad added to the published link angles: an uncalibrated link encoder (bring-up practice)")
    p.add_argument("--motor-offset", type=six("--motor-offset"), default=[0.0] * 6,
                   help="rad added to the published motor angles (link side)")
    p.add_argument("--ft-bias", type=six("--ft-bias"), default=[0.0] * 6,
                   help="wrench added to both published foot sensors, N N N Nm Nm Nm")
    p.add_argument("--resend", type=positive_float, default=0.2,
                   help="s without an answer before the frame is published again (default 0.2)")
    p.add_argument("--exit-after", type=positive_float, default=3.0,
                   help="s without any command, once one came, before the robot ends (default 3)")
    p.add_argument("--duration", type=finite_float, default=0.0, help="s of plant time, then end (0: no limit)")


def make_engine(engine: str, robot_config, io_period: float, noise_seed):
    """The plant for --engine, looked up by name in coman.sim (a clear error where this build
    has no such plant, e.g. mujoco before the MuJoCo plant is built)."""
    from . import sim
    options = {"io_period": io_period}
    if noise_seed is not None:
        options["sensors"] = {"noise": True, "seed": noise_seed}
    try:
        return sim.make_plant(engine, config=robot_config, **options)
    except (ValueError, RuntimeError, TypeError) as e:
        raise InputError(f"--engine {engine}: coman.sim.make_plant has no usable '{engine}' plant in this "
                         f"build ({e})") from None


def initial_posture(args):
    if args.q0 is not None and args.trajectory:
        raise InputError("--q0 and --trajectory: give one starting posture, not both")
    if args.q0 is not None:
        return args.q0
    if args.trajectory:
        from . import trajectory
        cols, _, num = trajectory.read_csv(args.trajectory)
        names = [c for c in cols if c != "phase"]
        return [float(num[0, names.index(f"q_{d}")]) for d in DRIVES]
    return None


def parse_push(s: str):
    try:
        f = [float(x) for x in s.split(",")]
    except ValueError:
        f = []
    if len(f) not in (3, 5):
        raise InputError(f"--push: expected MAG,START,DURATION[,DIR_X,DIR_Z], got '{s}'")
    return {"magnitude": f[0], "start": f[1], "duration": f[2],
            "direction": f[3:5] if len(f) == 5 else [1.0, 0.0]}


class SimRobot:
    """The lockstep protocol over any lcm.LCM object (the CLI's, or a test's memq://)."""

    def __init__(self, lc, cfg, plant, offsets=None, follow_phase=False):
        from coman.msgs import force_torque_t, joint_state_t, voltage_command_t, walk_state_t
        self.lc, self.plant, self.follow_phase = lc, plant, follow_phase
        self.ch_sensors, self.ch_ft = cfg.channel("robot_sensors"), cfg.channel("robot_ft")
        self.offsets = offsets or {"link": [0.0] * 6, "motor": [0.0] * 6, "ft": [0.0] * 6}
        self.js, self.ft = joint_state_t(), force_torque_t()
        self.js.num_joints = 6
        self.js.joint_name = list(DRIVES)
        self.answer = None            # the volts answering the current frame
        self.last_command = None      # time.monotonic() of the last command seen
        self.commands = self.resent = self.steps = 0
        self.tick_of, self.phase_of = {}, {}
        self.voltage_command_t, self.walk_state_t = voltage_command_t, walk_state_t
        lc.subscribe(cfg.channel("robot_command"), self._on_command)
        if follow_phase:
            lc.subscribe(cfg.channel("command"), self._on_tick_command)
            lc.subscribe(cfg.channel("walk"), self._on_walk)
        self.frame = None

    def _on_command(self, channel, data):
        d = lcm_io.safe_decode(self.voltage_command_t, data, finite=True)
        if not d or len(d.msg.volts) != 6:
            return
        self.last_command = time.monotonic()
        self.commands += 1
        if self.frame is not None and d.msg.sensor_seq == self.frame["seq"] and self.answer is None:
            self.answer = list(d.msg.volts)

    def _on_tick_command(self, channel, data):
        d = lcm_io.safe_decode(self.voltage_command_t, data)
        if d:
            self.tick_of[d.msg.sensor_seq] = d.msg.seq

    def _on_walk(self, channel, data):
        d = lcm_io.safe_decode(self.walk_state_t, data)
        if d:
            self.phase_of[d.msg.seq] = d.msg.phase

    def publish(self):
        """The plant's present frame, as the robot's raw readings (offsets added)."""
        f = self.frame = self.plant.sensors()
        o = self.offsets
        js = self.js
        js.utime, js.seq = int(f["utime"]), int(f["seq"])
        js.q = [float(v) + a for v, a in zip(f["q"], o["link"])]
        js.qdot = [float(v) for v in f["qdot"]]
        js.theta = [float(v) + a for v, a in zip(f["theta"], o["motor"])]
        js.theta_dot = [float(v) for v in f["theta_dot"]]
        js.tau = [float(v) for v in f["tau"]]
        self.ft.utime, self.ft.seq = js.utime, js.seq
        self.ft.left = [float(v) + b for v, b in zip(f["ft_left"], o["ft"])]
        self.ft.right = [float(v) + b for v, b in zip(f["ft_right"], o["ft"])]
        self.lc.publish(self.ch_sensors, js.encode())
        self.lc.publish(self.ch_ft, self.ft.encode())

    def _phase_for_answer(self, deadline):
        """The phase of the tick that answered the current frame (reduced plant)."""
        seq = self.frame["seq"]
        while time.monotonic() < deadline:
            tick = self.tick_of.get(seq)
            if tick is not None and tick in self.phase_of:
                self.tick_of.pop(seq, None)
                return PHASES[self.phase_of.pop(tick)]
            self.lc.handle_timeout(5)
        raise RuntimeError(f"no COMAN_VOLTAGE / COMAN_WALK record of the tick answering frame {seq}")

    def run(self, resend=0.2, exit_after=3.0, duration=0.0, stop=lambda: False):
        self.publish()
        sent = time.monotonic()
        while not stop():
            if self.answer is None:
                self.lc.handle_timeout(int(min(resend, 0.05) * 1000) or 1)
                now = time.monotonic()
                if self.answer is None:
                    if self.last_command is not None and now - self.last_command > exit_after:
                        return "the daemon went quiet"
                    if now - sent > resend:
                        self.publish()   # the same frame again (same seq, same values)
                        self.resent += 1
                        sent = now
                    continue
            volts, self.answer = self.answer, None
            if self.follow_phase:
                ph = self._phase_for_answer(time.monotonic() + 2.0)
                if ph != self.plant.phase:
                    self.plant.set_phase(ph)
            self.plant.step(volts)
            self.steps += 1
            if duration > 0 and self.plant.time >= duration - 1e-12:
                return "duration reached"
            self.publish()
            sent = time.monotonic()
        return "stopped"


def run(args) -> int:
    import lcm
    cfg = lcm_io.load_config(args.config)
    from . import default_config
    import yaml
    doc = yaml.safe_load(cfg.path.read_text(encoding="utf-8")) or {}   # load_config read it already
    rate = args.rate or doc.get("rate_hz")
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not 100 <= rate <= 5000:
        raise InputError(f"{cfg.path}: rate_hz: expected a control rate from 100 to 5000 Hz, got {rate!r}")
    rate = float(rate)
    phase = args.phase or str((doc.get("sim") or {}).get("initial_phase", "DS"))
    if phase not in PHASES:
        raise InputError(f"{cfg.path}: sim.initial_phase: expected DS, LSS or RSS, got {phase!r}")
    plant = make_engine(args.engine, args.robot_config or default_config(), 1.0 / rate, args.sensor_noise)
    q0 = initial_posture(args)
    plant.reset(q=q0, phase=phase)
    for s in args.push:
        plant.add_push(**parse_push(s))
    lc = lcm_io.open_lcm(args.lcm_url or cfg.url)
    robot = SimRobot(lc, cfg, plant, {"link": args.link_offset, "motor": args.motor_offset, "ft": args.ft_bias},
                     follow_phase=args.engine == "reduced")
    stopping = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stopping.append(True))
    print(f"coman sim-robot: {args.engine} plant at {rate:g} Hz on {robot.ch_sensors}/{robot.ch_ft} -> "
          f"{cfg.channel('robot_command')}, waiting for the daemon", file=sys.stderr, flush=True)
    why = robot.run(args.resend, args.exit_after, args.duration, stop=lambda: bool(stopping))
    print(f"coman sim-robot: {why}: {robot.steps} steps ({plant.time:.3f} s of plant time), "
          f"{robot.commands} commands, {robot.resent} frames sent again", file=sys.stderr, flush=True)
    return 0
