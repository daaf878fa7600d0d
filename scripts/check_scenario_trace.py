# Checks a `pliant run SCENE --stylus SCRIPT --trace T.csv` trace against a shipped scenario with
# the formulas of curriculum/include/pliant/curriculum/scoring.h, approximately: the trace has the
# rod tip, the handle force and the number of contacts per tick but not the contact points, so a
# contact is placed at the tip (the scripts touch with the working end). Used to design the good
# and bad scripts of scripts/generate_scenarios.py before the scorer exists; prints one JSON line.
#
# usage: python3 scripts/check_scenario_trace.py SCENARIO.json TRACE.csv [ANATOMY_DIR]
import csv, json, math, os, sys

def qrot(q, v):
  w, x, y, z = q
  def mul(a, b):
    return [a[0]*b[0]-a[1]*b[1]-a[2]*b[2]-a[3]*b[3], a[0]*b[1]+a[1]*b[0]+a[2]*b[3]-a[3]*b[2],
            a[0]*b[2]-a[1]*b[3]+a[2]*b[0]+a[3]*b[1], a[0]*b[3]+a[1]*b[2]-a[2]*b[1]+a[3]*b[0]]
  return mul(mul(q, [0] + list(v)), [w, -x, -y, -z])[1:]
def sub(a, b): return [x - y for x, y in zip(a, b)]
def dot(a, b): return sum(x * y for x, y in zip(a, b))
def norm(a): return math.sqrt(dot(a, a))

def load(scenario_path, anatomy_dir):
  sc = json.load(open(scenario_path))
  ref = sc['scene']
  scene_path = (os.path.join(os.path.dirname(scenario_path), '..', 'scenes', ref[len('@scenes/'):])
                if ref.startswith('@scenes/') else os.path.join(os.path.dirname(scenario_path), ref))
  scene = json.load(open(scene_path))
  frames = {}
  for o in scene['objects']:
    pose = o.get('pose', {})
    q = pose.get('rotation', [1, 0, 0, 0]); n = norm(q); q = [c / n for c in q]
    frames[o['name']] = (pose.get('position', [0, 0, 0]), q)
  return sc, scene, frames

def to_object(frames, name, p):
  if not name: return p
  pos, q = frames[name]
  return qrot([q[0], -q[1], -q[2], -q[3]], sub(p, pos))
def vec_to_object(frames, name, v):
  if not name: return v
  _, q = frames[name]
  return qrot([q[0], -q[1], -q[2], -q[3]], v)

def read_trace(path):
  rows = []
  with open(path) as f:
    for r in csv.DictReader(f):
      rows.append({'t': float(r['t_s']), 'f': [float(r['fx_n']), float(r['fy_n']), float(r['fz_n'])],
                   'tip': [float(r['tip_x_m']), float(r['tip_y_m']), float(r['tip_z_m'])],
                   'contacts': int(r['contacts'])})
  return rows

def episodes(flags):
  """Rising edges of a boolean sequence."""
  count, prev = 0, False
  for f in flags:
    if f and not prev: count += 1
    prev = f
  return count

def polyline_project(points, p):
  """(arc length of the closest point, distance) of p to the polyline."""
  best = (0.0, float('inf')); s0 = 0.0
  for a, b in zip(points, points[1:]):
    ab = sub(b, a); L = norm(ab)
    u = max(0.0, min(1.0, dot(sub(p, a), ab) / (L * L))) if L > 0 else 0.0
    c = [a[i] + u * ab[i] for i in range(3)]
    d = norm(sub(p, c))
    if d < best[1]: best = (s0 + u * L, d)
    s0 += L
  return best

def reached(flags, dt, dwell):
  """First time a flag stays on for dwell seconds, or None."""
  run = 0
  for i, f in enumerate(flags):
    run = run + 1 if f else 0
    if run * dt >= dwell - 1e-12: return i * dt
  return None

def main():
  scenario_path, trace_path = sys.argv[1], sys.argv[2]
  anatomy = (sys.argv[3] if len(sys.argv) > 3 else 'build/assets/anatomy').rstrip('/') + '/'
  sc, scene, frames = load(scenario_path, anatomy)
  rows = read_trace(trace_path)
  dt = rows[1]['t'] - rows[0]['t']
  force = sc['force']; band = force['band']; limit = force['limit']
  thr = force.get('contact_threshold', 0.02)
  mags = [norm(r['f']) for r in rows]
  in_contact = [r['contacts'] > 0 and m >= thr for r, m in zip(rows, mags)]
  out = {'scenario': sc['name'], 'trace': os.path.basename(trace_path), 'duration_s': round(rows[-1]['t'], 3),
         'peak_force_n': round(max(mags), 4), 'overshoots': episodes([m > limit for m in mags])}
  n_contact = sum(in_contact)
  out['force_band'] = round(sum(1 for c, m in zip(in_contact, mags) if c and band[0] <= m <= band[1]) / n_contact, 3) if n_contact else 1.0
  kind = sc['type']
  if kind == 'exploration':
    crown = json.load(open(anatomy + 'molar_crown.json'))
    gum = json.load(open(anatomy + 'molar_gingiva.json'))
    floor_z = crown['floor_z_m']
    half_x = max(p[0] for p in crown['floor_outline_m']); half_y = max(p[1] for p in crown['floor_outline_m'])
    taper = math.tan(math.radians(5.0)); tip_r = 1e-4; tol = 0.1e-3
    def cavity_radius(p):
      # radius of the tapered superellipse (p = 4) wall along the tip's direction at its height
      t = math.atan2(p[1], p[0])
      r0 = (abs(math.cos(t) / half_x) ** 4 + abs(math.sin(t) / half_y) ** 4) ** -0.25
      return r0 + taper * (p[2] - floor_z)
    results = {}
    for z in sc['targets']:
      flags = []
      for r, m in zip(rows, mags):
        p = to_object(frames, z['object'], r['tip'])
        touching = r['contacts'] > 0 and m >= z.get('min_force', 0.02)
        if z['region'] == 'floor':
          ok = touching and p[2] - floor_z < tip_r + tol and math.hypot(p[0], p[1]) < cavity_radius(p)
        else:
          lo, hi = z['clip']['min'], z['clip']['max']
          inside = all(lo[i] - tip_r - tol <= p[i] <= hi[i] + tip_r + tol for i in range(3))
          ok = touching and inside and math.hypot(p[0], p[1]) > cavity_radius(p) - tip_r - tol and p[2] - floor_z > tip_r + tol
        flags.append(ok)
      t = reached(flags, dt, z.get('dwell', 0.05))
      results[z['name']] = None if t is None else round(t, 3)
    out['targets_reached'] = results
    # forbidden gingiva: a contact with the tip outside the crown's cervical footprint, below the crest + 0.3 mm
    crest_r = [math.hypot(p[0], p[1]) for p in gum['crest_m']]
    g_flags = []
    for r in rows:
      p = to_object(frames, 'crown', r['tip'])
      g_flags.append(r['contacts'] > 0 and p[2] < gum['crest_z_m'] + 0.3e-3 and math.hypot(p[0], p[1]) > min(crest_r) - 0.2e-3)
    out['forbidden_contacts'] = episodes(g_flags)
  elif kind == 'probing':
    res = {}
    for s in sc['sites']:
      e, d = s['entry'], s['direction']
      best, f_at = 0.0, 0.0
      for r, m in zip(rows, mags):
        p = to_object(frames, s['object'], r['tip'])
        v = sub(p, e); depth = dot(v, d); lateral = norm([v[i] - depth * d[i] for i in range(3)])
        if lateral <= s['capture_radius'] and depth > best: best, f_at = depth, m
      res[s['name']] = {'depth_mm': round(best * 1e3, 3), 'ref_mm': s['reference_depth'] * 1e3,
                        'force_at_depth_n': round(f_at, 3), 'probed': best >= s['min_depth'],
                        'in_band': band[0] <= f_at <= band[1]}
    out['sites'] = res
  else:
    path = sc['path']; pts = path['points']
    # deviation over every tick (the scripts start and end on the path); arc length reached only
    # while within the deviation limit (a tip through the wall has not negotiated the canal), and
    # regardless of it (reached_arc_any_mm)
    best, best_any, devs = 0.0, 0.0, []
    lim = path.get('deviation_limit', 0.5e-3)
    for r in rows:
      p = to_object(frames, path.get('object', ''), r['tip'])
      s, d = polyline_project(pts, p)
      best_any = max(best_any, s); devs.append(d)
      if d <= lim: best = max(best, s)
    devs = devs or [0.0]
    out['reached_arc_mm'] = round(best * 1e3, 3)
    out['reached_arc_any_mm'] = round(best_any * 1e3, 3)
    out['max_deviation_mm'] = round(max(devs) * 1e3, 3)
    out['rms_deviation_mm'] = round(math.sqrt(sum(d * d for d in devs) / len(devs)) * 1e3, 3)
    if kind == 'canal':
      # apical component: handle force along the file's axis pushed back toward the hand (world +y)
      apical = [r['f'][1] for r in rows]
      out['peak_apical_n'] = round(max(apical), 4)
      out['apical_overshoots'] = episodes([a > force['apical_limit'] for a in apical])
      wl = path['working_length']; tol = path.get('working_length_tolerance', 0.5e-3)
      out['working_length_reached'] = best >= wl - tol
    else:
      results = {}
      for z in sc['targets']:
        c = z['center']; rad = z['radius']
        flags = [norm(sub(to_object(frames, z['object'], r['tip']), c)) <= rad for r in rows]
        t = reached(flags, dt, z.get('dwell', 0.05))
        results[z['name']] = None if t is None else round(t, 3)
      out['targets_reached'] = results
      out['closest_to_target_mm'] = round(min(norm(sub(to_object(frames, z['object'], r['tip']), z['center'])) for r in rows for z in sc['targets'][:1]) * 1e3, 3)
  print(json.dumps(out))

if __name__ == '__main__':
  main()
