"""``arm_selforg animate``: a GIF or MP4 of the arm, its objects and the hand's trail, with the
dissipation f and the potential U running beside it (like the paper's videos S1-S6). The
paper's planar arm is drawn in its plane; a chain (a URDF's robot) from above and from the
side, its links from joint to joint, the objects on their disc.

Two sources: ``--config YAML`` simulates with the engine (its trace), a bag path replays what
the nodes recorded (``joint_states``, ``targets``, ``controller/internals``; read with
:mod:`arm_selforg.bag.reader`, CDR decoded by :mod:`arm_selforg.nodes.bag_ros`) on the
messages' own clock (their stamps: simulated time when the controller publishes /clock), from
the arm's first state on.
MP4 needs ``imageio-ffmpeg``.
"""
from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass, field

import numpy as np
from ..cli import finite

HELP = 'render a GIF/MP4 of the arm, the objects, the hand trail and f, U (from a run or a bag)'


MAX_END_S = 1e4
"""Latest simulated second shown: the run is traced from t = 0 every 0.05 s (1e4 s = 2e5 rows)."""


def add_arguments(p) -> None:
    p.add_argument('bag', nargs='?', help='a bag recorded by `arm_selforg record` (directory or '
                   '.mcap); or use --config')
    p.add_argument('--config', action='append', default=[],
                   help='simulate this ROS 2 parameter YAML instead of reading a bag '
                        '(repeatable)')
    p.add_argument('--simulate', action='store_true',
                   help='simulate the presets (no --config needed) instead of reading a bag')
    p.add_argument('--variant', help='with --config/--simulate: switch to this variant with '
                   'its preset')
    p.add_argument('--seed', type=int, help='with --config: seed of the objects')
    p.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                   help='override a parameter (with --config), e.g. --set n_targets=8')
    p.add_argument('--out', required=True, help='output file, .gif or .mp4')
    p.add_argument('--start', type=finite, default=0.0, help='first simulated second shown')
    p.add_argument('--duration', type=finite, default=60.0,
                   help='simulated seconds shown (default 60)')
    p.add_argument('--speed', type=finite, default=4.0,
                   help='simulated seconds per video second (default 4)')
    p.add_argument('--fps', type=int, default=20, help='frames per second (default 20)')
    p.add_argument('--trail', type=finite, default=8.0, help='hand trail length in s (default 8)')
    p.add_argument('--window', type=finite, default=40.0,
                   help='seconds of f and U shown beside the arm (default 40)')
    p.add_argument('--frame', metavar='PNG', help='also write the middle frame as a PNG')
    p.add_argument('--dpi', type=int, default=80, help='resolution (default 80 dpi)')


@dataclass
class Movie:
    """What is drawn, sampled on a regular time grid."""

    t: np.ndarray
    points: np.ndarray           # (frames, m, 3): the arm from its base to the hand (m, base)
    targets: np.ndarray          # (frames, n, 3): the objects (m, base frame)
    f: np.ndarray
    U: np.ndarray
    reach: float                 # the arm's reach L (m)
    centre: tuple                # the objects' disc: its centre (m, base frame) and radius
    r_area: float
    planar: bool                 # the paper's arm: one view, its plane
    E_t: float | None = None
    following: np.ndarray | None = None
    bias: np.ndarray | None = None
    title: str = ''
    hist: dict = field(default_factory=dict)   # full-resolution t, f, U for the side panel


def movie_from_config(args) -> Movie:
    from argparse import Namespace

    from ..core.arms import of as arm_of
    from ..core.engine import run
    from ..graph.joints import joints_of
    from .simulate import build_params
    params = build_params(Namespace(config=args.config, variant=args.variant, set=args.set,
                                    seed=args.seed, integrator=None, dt=None))
    dt = params.dt
    end = args.start + args.duration
    steps = int(math.ceil(end / dt)) + 1
    frame_dt = args.speed / args.fps
    every = max(1, int(round(frame_dt / dt)))
    fine = max(1, int(round(0.05 / dt)))          # side panel resolution: 0.05 s
    res = run(params, steps, trace_every=fine, trace_rows=steps // fine + 1)
    tr = res.trace
    col = res.columns
    n = params.n_targets
    stride = max(1, every // fine)
    tcol = tr[:, col['t']]
    sel = np.nonzero((tcol >= args.start - 1e-9) & (tcol < end - 1e-9))[0][::stride]
    arm = joints_of(params)
    Q = tr[sel][:, [col[c] for c in arm_of(params).COORDINATES]]
    targets = np.stack([tr[sel][:, [col[f'{c}_{i}'] for i in range(n)]] if f'{c}_0' in col
                        else np.full((len(sel), n), arm.origin[2]) for c in 'xyz'], axis=-1)
    return Movie(
        t=tr[sel, col['t']], points=params.arm_module.points(params, Q), targets=targets,
        f=tr[sel, col['f']], U=tr[sel, col['U']], reach=params.L, centre=arm.origin,
        r_area=params.r_area, planar=arm.planar, E_t=params.E_t,
        following=tr[sel, col['following']],
        bias=tr[sel][:, [col[f'b_{i}'] for i in range(n)]]
        if params.variant_module.bias_rate is not None else None,
        title=f'{params.variant}, n = {n}, v_max = {params.v_max:g} m/s, seed {params.seed}',
        hist={'t': tr[:, col['t']], 'f': tr[:, col['f']], 'U': tr[:, col['U']],
              'following': tr[:, col['following']]})


def movie_from_bag(args) -> Movie:
    from ..analysis import stored_configuration
    from ..bag.reader import BagError, open_bag
    from ..cli import UserError
    from ..core.config import resolve
    from ..graph.internals import Decoder, InternalsError
    from ..analysis import stored_arm
    from ..graph.inputs import InputError, joint_positions
    from ..graph.topics import TOPIC_INTERNALS, TOPIC_JOINT_STATES, TOPIC_TARGETS
    from ..nodes.bag_ros import DecodeError, deserialize
    try:
        bag = open_bag(args.bag)
    except BagError as exc:
        raise UserError(str(exc)) from None
    wanted = {TOPIC_JOINT_STATES: 'sensor_msgs/msg/JointState',
              TOPIC_TARGETS: 'geometry_msgs/msg/PoseArray',
              TOPIC_INTERNALS: 'std_msgs/msg/Float64MultiArray'}
    topics = {name.lstrip('/'): info for name, info in bag.topics().items()}
    for name, info in topics.items():
        want = wanted.get(name)
        if want is not None and info.type != want:
            raise UserError(f'{args.bag}: topic /{name} has type {info.type or "(unknown)"}, '
                            f'expected {want}: not a bag of this suite')
    missing = [f'/{t}' for t in (TOPIC_JOINT_STATES, TOPIC_TARGETS) if t not in topics]
    if missing:
        raise UserError(f'{args.bag}: no {" and no ".join(missing)} topic: nothing to draw '
                        f'(topics: {", ".join(sorted(bag.topics())) or "none"})')
    stored = stored_configuration(bag.custom_data().get('arm_selforg.params') or '')
    if stored is None:
        print(f'note: {args.bag} has no readable stored parameters: the arm of '
              'config/model.yaml is drawn', file=sys.stderr)
        stored = resolve([])
    params, arm = stored.params, stored_arm(stored)
    names = {t.lstrip('/') for t in wanted}
    joints, targets, internals = [], [], []
    decoder = Decoder()
    for m in bag.messages():
        topic = m.topic.lstrip('/')
        if topic not in names:
            continue
        if m.type != wanted[topic]:
            raise UserError(f'{args.bag}: topic {m.topic} has type {m.type or "(unknown)"}, '
                            f'expected {wanted[topic]}: not a bag of this suite')
        try:
            msg = deserialize(m.data, m.type)
        except DecodeError as exc:
            raise UserError(f'{args.bag}: {m.topic} at {m.log_time} ns: {exc}') from None
        # time: the messages' own (header.stamp; the internals row's t, the controller's
        # stamp): simulated time for a simulated arm, in lockstep too, whose bag was written
        # faster than real time
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec \
            if topic != TOPIC_INTERNALS else None
        if topic == TOPIC_JOINT_STATES:
            try:
                q = arm.coordinates(joint_positions(msg.name, msg.position, arm.names))
            except InputError:
                continue            # another arm's joints or a malformed message
            joints.append((t, q))
        elif topic == TOPIC_TARGETS:
            targets.append((t, [(p.position.x, p.position.y, p.position.z)
                                for p in msg.poses]))
        else:
            try:
                row = decoder.decode(msg.data, msg.layout.dim[0].label if msg.layout.dim
                                     else None)
            except (InternalsError, AttributeError):
                continue            # an unreadable row is left out of the f, U panel
            internals.append((row.t, row))
    if not joints or not targets:
        raise UserError(f'{args.bag}: needs {TOPIC_JOINT_STATES} and {TOPIC_TARGETS} messages '
                        f'(found {len(joints)} and {len(targets)})')
    joints.sort(key=lambda x: x[0])
    targets.sort(key=lambda x: x[0])        # lockstep: published ahead, in stamp order anyway
    t0 = joints[0][0]                       # the arm's first state
    jt = np.array([j[0] for j in joints]) - t0
    tt = np.array([x[0] for x in targets]) - t0
    n = max(len(x[1]) for x in targets)
    tpos = np.full((len(targets), n, 3), np.nan)
    for k, (_, pos) in enumerate(targets):
        tpos[k, :len(pos)] = pos
    end = min(jt[-1], args.start + args.duration)
    grid = np.arange(args.start, end, args.speed / args.fps)
    if len(grid) < 2:
        raise UserError(f'{args.bag}: only {jt[-1]:.1f} s recorded, nothing after --start '
                        f'{args.start}')
    ji = np.clip(np.searchsorted(jt, grid, side='right') - 1, 0, len(jt) - 1)
    ti = np.clip(np.searchsorted(tt, grid, side='right') - 1, 0, len(tt) - 1)
    f = U = np.full(len(grid), np.nan)
    hist = {}
    if internals:
        it = np.array([x[0] for x in internals]) - t0
        Uv = np.array([x[1].U for x in internals])
        fv = np.array([x[1].f for x in internals])
        ii = np.clip(np.searchsorted(it, grid, side='right') - 1, 0, len(it) - 1)
        f, U = fv[ii], Uv[ii]
        hist = {'t': it, 'f': fv, 'U': Uv}
    Q = np.array([joints[i][1] for i in ji])
    return Movie(t=grid, points=params.arm_module.points(params, Q), targets=tpos[ti], f=f,
                 U=U, reach=params.L, centre=arm.origin, r_area=params.r_area,
                 planar=arm.planar, E_t=internals[-1][1].E_t if internals else params.E_t,
                 title=os.path.basename(os.path.abspath(args.bag)), hist=hist)


def render(movie: Movie, out: str, *, fps: int, trail: float, window: float, dpi: int,
           frame_png: str | None = None) -> int:
    """Write the animation; returns the number of frames."""
    import imageio.v2 as imageio
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from ..figures import BLUE, GREY, RED, SHADE, target_colour
    ext = os.path.splitext(out)[1].lower()
    fig = plt.figure(figsize=(10, 5), dpi=dpi)
    gs = fig.add_gridspec(2, 2, width_ratios=[1.05, 1.25])
    # the views: the paper's arm in its plane (x, y); a chain from above (x, y) and from the
    # side (x, z), each with the objects' disc (a circle from above, a line from the side)
    views = [(gs[:, 0], (0, 1))] if movie.planar else [(gs[0, 0], (0, 1)), (gs[1, 0], (0, 2))]
    n = movie.targets.shape[1]
    cx, cy, cz = movie.centre
    pts = movie.points
    views_drawn = []
    for spec, (a, b) in views:
        ax = fig.add_subplot(spec)
        if movie.planar:
            lim = max(movie.reach, movie.r_area) * 1.08
            ax.set_xlim(-lim, lim)
            ax.set_ylim(-lim, lim)
        else:
            lo = np.nanmin(np.concatenate([pts[:, :, (a, b)].reshape(-1, 2), movie.targets[
                :, :, (a, b)].reshape(-1, 2)]), axis=0)
            hi = np.nanmax(np.concatenate([pts[:, :, (a, b)].reshape(-1, 2), movie.targets[
                :, :, (a, b)].reshape(-1, 2)]), axis=0)
            pad = 0.08 * movie.reach
            ax.set_xlim(lo[0] - pad, hi[0] + pad)
            ax.set_ylim(lo[1] - pad, hi[1] + pad)
            ax.set_xlabel('x (m)', fontsize=8)
            ax.set_ylabel('yz'[b - 1] + ' (m)', fontsize=8)
            ax.tick_params(labelsize=7)
        ax.set_aspect('equal')
        if b == 1:
            ax.add_patch(plt.Circle((cx, cy), movie.r_area, fill=False, color=GREY, ls=':',
                                    lw=1))
        else:
            ax.plot([cx - movie.r_area, cx + movie.r_area], [cz, cz], ':', color=GREY, lw=1)
        if movie.planar:
            ax.set_xticks([])
            ax.set_yticks([])
        (trail_line,) = ax.plot([], [], '-', color=BLUE, lw=1.2, alpha=0.6)
        (arm_line,) = ax.plot([], [], '-o', color='k', lw=4 if movie.planar else 2.5,
                              ms=6 if movie.planar else 3.5, mfc='w', solid_capstyle='round')
        (hand_dot,) = ax.plot([], [], 'o', color=BLUE, ms=7, mec='k', zorder=7)
        ax.plot([0], [0], 's', color='k', ms=9, zorder=6)
        tdots = ax.scatter(np.zeros(n), np.zeros(n), s=90,
                           c=[target_colour(i) for i in range(n)], edgecolors='k', zorder=5)
        views_drawn.append(((a, b), trail_line, arm_line, hand_dot, tdots))
    ax = views_drawn[0][1].axes
    ax.set_title(movie.title + ('' if movie.planar else ': from above, from the side'),
                 fontsize=10)
    clock = ax.text(0.02, 0.97, '', transform=ax.transAxes, va='top', fontsize=9)
    phase = ax.text(0.98, 0.97, '', transform=ax.transAxes, va='top', ha='right', fontsize=9)
    axf = fig.add_subplot(gs[0, 1])
    axu = fig.add_subplot(gs[1, 1], sharex=axf)
    h = movie.hist or {'t': movie.t, 'f': movie.f, 'U': movie.U}
    ht, hf, hU = np.asarray(h['t']), np.asarray(h['f']), np.asarray(h['U'])
    hfol = np.asarray(h['following']) > 0.5 if 'following' in h else None
    (f_line,) = axf.plot([], [], color=RED, lw=0.9)
    axf.axhline(0, color='k', lw=0.5)
    axf.set_ylabel('f (1/s)', color=RED)
    (u_line,) = axu.plot([], [], color=BLUE, lw=0.9)
    if movie.E_t is not None:
        axu.axhline(movie.E_t, color=GREY, ls='--', lw=0.8)
        axu.text(0.99, 0.02, '$E_t$', transform=axu.transAxes, ha='right', fontsize=8,
                 color=GREY)
    axu.set_ylabel('U (J)', color=BLUE)
    axu.set_xlabel('t (s)')
    if hfol is not None:
        axf.set_title('shaded: following, Eq. (9)', fontsize=8, loc='right')
    for a in (axf, axu):
        a.grid(alpha=0.3)
    fin = np.isfinite(hf)
    if fin.any():
        axf.set_ylim(np.nanmin(hf) * 1.1 - 0.1, np.nanmax(hf) * 1.1 + 0.1)
        axu.set_ylim(-0.02 * np.nanmax(hU) - 0.01, np.nanmax(hU) * 1.05 + 0.01)
    shades = []
    cur = [a.axvline(0, color='k', lw=1) for a in (axf, axu)]
    fig.tight_layout()
    frame_dt = movie.t[1] - movie.t[0] if len(movie.t) > 1 else 1.0
    ntrail = max(1, int(round(trail / frame_dt)))
    if ext == '.gif':
        writer = imageio.get_writer(out, mode='I', duration=1000.0 / fps, loop=0)
    else:
        writer = imageio.get_writer(out, fps=fps, codec='libx264', quality=7,
                                    macro_block_size=1, ffmpeg_log_level='error')
    mid = len(movie.t) // 2
    try:
        for k in range(len(movie.t)):
            t = movie.t[k]
            first = max(0, k - ntrail)
            for (a, b), trail_line, arm_line, hand_dot, tdots in views_drawn:
                arm_line.set_data(pts[k, :, a], pts[k, :, b])
                trail_line.set_data(pts[first:k + 1, -1, a], pts[first:k + 1, -1, b])
                hand_dot.set_data([pts[k, -1, a]], [pts[k, -1, b]])
                tdots.set_offsets(movie.targets[k][:, (a, b)])
                if movie.bias is not None:
                    tdots.set_sizes(60 + 200 * np.clip(movie.bias[k], 0, None))
            clock.set_text(f't = {t:7.1f} s')
            if movie.following is not None:
                phase.set_text('following' if movie.following[k] > 0.5 else 'exploring')
            left = max(t - window * 0.8, float(ht[0]) if len(ht) else t)
            axf.set_xlim(left, left + window)
            seen = (ht <= t) & (ht >= t - window)
            f_line.set_data(ht[seen], hf[seen])
            u_line.set_data(ht[seen], hU[seen])
            for c in cur:
                c.set_xdata([t, t])
            if hfol is not None:
                for sh in shades:
                    sh.remove()
                shades = [a.fill_between(ht[seen], 0, 1, where=hfol[seen], color=SHADE,
                                         alpha=0.3, lw=0, transform=a.get_xaxis_transform())
                          for a in (axf, axu)]
            fig.canvas.draw()
            img = np.asarray(fig.canvas.buffer_rgba())[:, :, :3]
            writer.append_data(img)
            if frame_png and k == mid:
                imageio.imwrite(frame_png, img)
    finally:
        writer.close()
        plt.close(fig)
    return len(movie.t)


def run(args) -> int:
    from ..cli import UserError, check_output
    simulate = bool(args.config) or args.simulate
    if bool(args.bag) == simulate:
        raise UserError('give either a bag or --config YAML / --simulate (exactly one)')
    ext = os.path.splitext(args.out)[1].lower()
    if ext not in ('.gif', '.mp4'):
        raise UserError(f'--out {args.out}: the name must end in .gif or .mp4')
    if ext == '.mp4':
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise UserError('.mp4 needs the imageio-ffmpeg package (pip install '
                            'imageio-ffmpeg); or write a .gif') from None
    for name in ('duration', 'speed', 'trail', 'window'):
        if not getattr(args, name) > 0:
            raise UserError(f'--{name} {getattr(args, name)}: allowed > 0')
    if args.start < 0:
        raise UserError(f'--start {args.start}: allowed >= 0')
    if not 1 <= args.fps <= 60:
        raise UserError(f'--fps {args.fps}: allowed 1..60')
    if not 10 <= args.dpi <= 600:
        raise UserError(f'--dpi {args.dpi}: allowed 10..600')
    if simulate and args.start + args.duration > MAX_END_S:
        raise UserError(f'--start + --duration = {args.start + args.duration:g} s: allowed '
                        f'<= {MAX_END_S:g} s (the run is traced from t = 0)')
    if args.bag and (args.set or args.variant or args.seed is not None):
        raise UserError('--set, --variant and --seed apply to --config/--simulate only')
    for opt, path in (('--out', args.out), ('--frame', args.frame)):
        if path:
            check_output(path, opt)
    if args.frame and os.path.splitext(args.frame)[1].lower() != '.png':
        raise UserError(f'--frame {args.frame}: the name must end in .png')
    movie = movie_from_bag(args) if args.bag else movie_from_config(args)
    try:
        frames = render(movie, args.out, fps=args.fps, trail=args.trail, window=args.window,
                        dpi=args.dpi, frame_png=args.frame)
    except OSError as exc:      # checked before; a full disk at the end
        raise UserError(f'cannot write {exc.filename or args.out}: {exc.strerror or exc}; '
                        'nothing was kept (rerun with another --out)') from None
    print(f'wrote {args.out}: {frames} frames, {frames / args.fps:.1f} s of video for '
          f'{movie.t[-1] - movie.t[0]:.1f} s simulated')
    return 0
