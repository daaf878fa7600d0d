# Generates the four shipped scenarios of issue 5 (assets/scenarios/*.json), their new scenes
# (assets/scenes/cavity_exploration.json, periodontal_probing.json) and a good and a bad stylus
# script each (assets/scripts/NAME-good.json, NAME-bad.json) from the procedural anatomy sidecars,
# so no coordinate is copied by hand. Zone, site and path coordinates are metres in the named
# object's frame (the sidecars' frame); scripts are in the device (world) frame in mm.
# The existing scenes/scripts of scripts/generate_scenes.py are not touched (their trace hashes are
# tested); the frame conventions and the small JSON helpers below are the same as there.
#
# usage: python3 scripts/generate_scenarios.py [--demo] [ANATOMY_DIR] [ASSET_DIR]
#        (defaults: build/assets/anatomy/ assets/)
#   --demo  also writes the good script of each new scene as its demo script
#           (assets/scripts/SCENE.json, the one `pliant run SCENE` uses without --stylus)
import json, math, os, re, sys

ARGS = [a for a in sys.argv[1:] if a != '--demo']
DEMO = '--demo' in sys.argv[1:]
A = (ARGS[0].rstrip('/') + '/') if len(ARGS) > 0 else 'build/assets/anatomy/'
OUT = (ARGS[1].rstrip('/') + '/') if len(ARGS) > 1 else 'assets/'
for d in ('scenes', 'scripts', 'scenarios'):
  os.makedirs(OUT + d, exist_ok=True)
mol = json.load(open(A + 'molar_crown.json')); gum = json.load(open(A + 'molar_gingiva.json'))
can = json.load(open(A + 'canal_tooth.json')); sul = json.load(open(A + 'sulcus.json'))
ves = json.load(open(A + 'vessel.json'))
SHIPPED = json.load(open(OUT + 'scenes/cavity_molar.json'))  # device and simulation blocks reused

# ---------- helpers (as in generate_scenes.py) ----------
s2 = math.sqrt(0.5)
QT = [0, 0, s2, s2]  # tooth frame (z up) -> device frame (y up): x -> -x, y -> z, z -> y
def Rt(p): return [-p[0], p[2], p[1]]
def add(a, b): return [x + y for x, y in zip(a, b)]
def sub(a, b): return [x - y for x, y in zip(a, b)]
def scl(a, k): return [x * k for x in a]
def dot(a, b): return sum(x * y for x, y in zip(a, b))
def norm(a): return math.sqrt(dot(a, a))
def unit(a): return scl(a, 1 / norm(a))
def cross(a, b): return [a[1]*b[2]-a[2]*b[1], a[2]*b[0]-a[0]*b[2], a[0]*b[1]-a[1]*b[0]]
def mm(v): return [x * 1e3 for x in v]
def r4(v): return [round(x, 4) + 0.0 for x in v]
def r6(v): return [round(x, 6) + 0.0 for x in v]
def r7(v): return [round(x, 7) + 0.0 for x in v]
def qmul(a, b):
  w1, x1, y1, z1 = a; w2, x2, y2, z2 = b
  return [w1*w2-x1*x2-y1*y2-z1*z2, w1*x2+x1*w2+y1*z2-z1*y2, w1*y2-x1*z2+y1*w2+z1*x2, w1*z2+x1*y2-y1*x2+z1*w2]
def qaxis(axis, deg):
  h = math.radians(deg) / 2; a = unit(axis)
  return [math.cos(h)] + scl(a, math.sin(h))
def qrot(q, v):
  p = qmul(qmul(q, [0] + list(v)), [q[0], -q[1], -q[2], -q[3]])
  return p[1:]
def qbetween(a, b):
  # the shortest rotation taking unit a to unit b
  a = unit(a); b = unit(b); c = cross(a, b); s = norm(c)
  if s < 1e-12: return [1, 0, 0, 0]
  return qaxis(c, math.degrees(math.atan2(s, dot(a, b))))
def clean(o):
  if isinstance(o, float):
    if o == 0: return 0
    if o == int(o) and abs(o) < 1e6: return int(o)
    return o
  if isinstance(o, list): return [clean(x) for x in o]
  if isinstance(o, dict): return {k: clean(v) for k, v in o.items()}
  return o
def dumps(o):
  t = json.dumps(clean(o), indent=2, ensure_ascii=False)
  num = r'-?[0-9][0-9.e+-]*'
  t = re.sub(r'\[\s*(' + num + r'(?:,\s*' + num + r')*)\s*\]', lambda m: '[' + re.sub(r',\s*', ', ', m.group(1)) + ']', t)
  arr = r'\[[^\[\]\n]*\]'
  t = re.sub(r'\[\s*(' + arr + r'(?:,\s*' + arr + r')*)\s*\]', lambda m: '[' + re.sub(r'\],\s*\[', '], [', m.group(1)) + ']', t)
  return t + '\n'
DEMO_OF = {'cavity_exploration-good': 'cavity_exploration', 'periodontal_probing-good': 'periodontal_probing',
           'vessel_navigation-good': 'vessel_navigation'}  # canal_negotiation runs the shipped canal_niti scene
def write(sub_dir, name, obj):
  open(OUT + sub_dir + '/' + name + '.json', 'w').write(dumps(obj))
  if DEMO and sub_dir == 'scripts' and name in DEMO_OF:
    open(OUT + 'scripts/' + DEMO_OF[name] + '.json', 'w').write(dumps(obj))
def script(description, start, rotation, segments):
  return {"schema": 1, "description": description, "units": "mm",
          "start": {"position": r4(start), "rotation": r6(rotation)}, "segments": segments}
def move(to, duration, rotation=None, interpolation="smooth"):
  s = {"type": "move", "to": r4(to)}
  if rotation is not None: s["rotation"] = r6(rotation)
  s.update({"duration": duration, "interpolation": interpolation})
  return s
def press(direction, force, speed, hold, timeout):
  return {"type": "press", "direction": r6(direction), "force": force, "speed": speed, "hold": hold, "timeout": timeout}
def hold(duration): return {"type": "hold", "duration": duration}
DEVICE = SHIPPED["device"]

# =====================================================================================
# 1. cavity_exploration: explorer in the molar's Class I cavity, floor + four walls.
# =====================================================================================
MOL_POS = [0, -5.0, 0]  # mm, the crown pose of cavity_molar
floor_z = mol['floor_z_m'] * 1e3
outline = [mm(p) for p in mol['floor_outline_m']]
a_floor = max(p[0] for p in outline); b_floor = max(p[1] for p in outline)  # floor half-length (x), half-width (y)
margin_top = max(p[2] for p in mol['margin_m']) * 1e3
TAPER = math.radians(5.0)  # molar_crown.h default wall taper
def crown_to_world(p): return add(Rt(p), MOL_POS)
# Explorer point in the handle frame (mm): 14 mm shank, 90 and 120 deg bends on 3 mm, 2 mm point.
end2 = [3 + 3 * math.sin(2 * math.pi / 3), 0, -17 - 3 * (1 - math.cos(2 * math.pi / 3))]
TIP_H = add(end2, scl([-0.5, 0, -math.sqrt(0.75)], 2.0))
TIP_RADIUS = 0.1  # mm, the point's 0.2 mm end
QV = qaxis([1, 0, 0], -90)  # stylus vertical: handle -z -> world -y
def explorer_q(yaw): return qmul(qaxis([0, 1, 0], yaw), QV)
def explorer_stylus(tip_w, q): return sub(tip_w, qrot(q, TIP_H))
# Walls: outward direction in the crown frame; yaw that turns the hook (handle +x) away from the
# wall so the point touches first (the hook's lower bend is 1 mm beyond the point in +x).
WALLS = [  # name, crown-frame outward direction, yaw (deg), clip box (crown frame, mm)
  ("mesial", [1, 0, 0], 0, ([1.0, -1.0, floor_z - 0.5], [4.0, 1.0, margin_top + 1.0])),
  ("distal", [-1, 0, 0], 180, ([-4.0, -1.0, floor_z - 0.5], [-1.0, 1.0, margin_top + 1.0])),
  ("buccal", [0, 1, 0], 90, ([-1.4, 0.8, floor_z - 0.5], [1.4, 4.0, margin_top + 1.0])),
  ("lingual", [0, -1, 0], -90, ([-1.4, -4.0, floor_z - 0.5], [1.4, -0.8, margin_top + 1.0])),
]
HOVER_Z = mol['crown_height_m'] * 1e3 + 1.5  # tip 1.5 mm above the highest cusp: the whole hook clears the crown
WALL_Z = floor_z + 0.6  # wall touches 0.6 mm above the floor (clear of the line angle)
def wall_radius(direction, z):
  half = a_floor if direction[0] != 0 else b_floor
  return half + math.tan(TAPER) * (z - floor_z)
def wall_touch(name, direction, yaw, force, hold_s):
  """Segments: hover above the centre with the hook turned away from the wall, descend, approach
  to 0.3 mm short of the wall, press toward it, come back, rise."""
  q = explorer_q(yaw)
  back = scl(direction, 0.6)  # start the descent 0.6 mm from the centre toward the wall
  hover = crown_to_world(add(back, [0, 0, HOVER_Z]))
  low = crown_to_world(add(back, [0, 0, WALL_Z]))
  near = crown_to_world(add(scl(direction, wall_radius(direction, WALL_Z) - TIP_RADIUS - 0.3), [0, 0, WALL_Z]))
  d_w = Rt(direction)
  return [move(explorer_stylus(hover, q), 0.8, q), move(explorer_stylus(low, q), 0.6),
          move(explorer_stylus(near, q), 0.3), press(d_w, force, 2, hold_s, 2),
          move(explorer_stylus(low, q), 0.3), move(explorer_stylus(hover, q), 0.6)]
def floor_touch(force, hold_s, speed=2):
  q = explorer_q(0)
  hover = crown_to_world([0, 0, HOVER_Z]); above = crown_to_world([0, 0, floor_z + 0.1])
  return [move(explorer_stylus(hover, q), 0.8, q), move(explorer_stylus(above, q), 0.8),
          press([0, -1, 0], force, speed, hold_s, 3), move(explorer_stylus(hover, q), 0.6)]
# Gingiva: a point halfway down the oral slope on the mesial side (crown +x), touched from above
# with the hook turned away from the crown (yaw 180: handle +x -> world -x = crown +x).
g_crest = mm(gum['crest_m'][0]); g_outer = mm(gum['outer_top_m'][0])
g_touch = scl(add(g_crest, g_outer), 0.5)
def gingiva_touch(force, hold_s):
  q = explorer_q(180)
  hover = crown_to_world(add(g_touch, [0, 0, 3.0])); above = crown_to_world(add(g_touch, [0, 0, 0.3]))
  return [move(explorer_stylus(hover, q), 0.8, q), move(explorer_stylus(above, q), 0.6),
          press([0, -1, 0], force, 2, hold_s, 2), move(explorer_stylus(hover, q), 0.6)]
start_q = explorer_q(0)
cav_start = explorer_stylus(crown_to_world([0, 0, HOVER_Z + 10]), start_q)
cav_end = [move(cav_start, 0.8, start_q)]
good = floor_touch(0.3, 0.3)
for name, d, yaw, _ in WALLS: good += wall_touch(name, d, yaw, 0.3, 0.3)
bad = floor_touch(1.5, 0.5, speed=5)
for name, d, yaw, _ in WALLS[:3]: bad += wall_touch(name, d, yaw, 0.3, 0.3)
bad += gingiva_touch(0.3, 0.3)
write('scripts', 'cavity_exploration-good', script(
  "Good cavity exploration: the explorer's point touches the floor (centre, pressed 0.3 N) and each wall "
  "(mesial, distal, buccal, lingual; 0.6 mm above the floor, pressed 0.3 N toward the wall) and is lifted "
  "out between touches to %.2f mm above the crown base (1.5 mm above the highest cusp) where the stylus turns "
  "about the vertical so the hook points away from the next wall (yaw 0, 180, 90, -90 deg). Point in the handle "
  "frame %s mm; stylus = point target - R point; crown at %s mm, floor at z %.4f mm (crown frame)."
  % (HOVER_Z, r4(TIP_H), MOL_POS, floor_z), cav_start, start_q, good + cav_end))
write('scripts', 'cavity_exploration-bad', script(
  "Bad cavity exploration: presses the floor with 1.2 N (over the 1 N limit), touches the mesial, distal and "
  "buccal walls but never the lingual one, then presses the gingiva's oral slope beside the mesial surface "
  "(crown frame %s mm, halfway between crest and outer edge) with 0.3 N." % r4(g_touch),
  cav_start, start_q, bad + cav_end))
cav_scene = json.loads(json.dumps(SHIPPED))
cav_scene.update({"name": "cavity_exploration", "default": False,
  "description": "Cavity exploration: the cavity_molar scene (explorer, procedural molar with a Class I cavity, "
  "enamel 1400 N/m) plus a gingival collar around the crown's cervical margin (procedural molar_gingiva: crest "
  "1 mm above the cervix, 0.1 mm from the crown, 3 mm wide), same pose as the crown. Gingiva is soft tissue: "
  "300 N/m (as the shipped sulcus and vessel tissue, well under the 1480 N/m passive limit), damping 0.1 N s/m, "
  "wet-tissue friction 0.3/0.2."})
del cav_scene["default"]
cav_scene["objects"] = [SHIPPED["objects"][0], {"name": "gingiva", "mesh": "@anatomy/molar_gingiva.stl", "units": "mm",
  "pose": SHIPPED["objects"][0]["pose"],
  "contact": {"stiffness": 300, "damping": 0.1, "mu_static": 0.3, "mu_dynamic": 0.2}}]
write('scenes', 'cavity_exploration', cav_scene)
CAV_FORCE = {"band": [0.1, 0.6], "limit": 1.0, "contact_threshold": 0.02}
cavity_scenario = {
  "schema": 1, "name": "cavity_exploration", "title": "Cavity exploration with an explorer",
  "description": "Explore a Class I occlusal cavity of a mandibular molar with a #23 explorer: touch the floor "
  "and the mesial, distal, buccal and lingual walls, keep off the gingiva. Tactile exploration uses light force: "
  "the band 0.1-0.6 N is what a light pen grasp gives; 1 N is the limit because forcing an explorer into enamel "
  "can cavitate demineralised surfaces (Ekstrand, Qvist & Thylstrup 1987, Caries Res 21: 368-374) and a "
  "clinician reads the surface with a touch, not a push. Walls are the sidecar's wall region clipped by boxes "
  "in the crown frame (x mesial, y buccal; corners of the rounded outline excluded); the floor is its floor "
  "region. Time target 25 s, limit 90 s.",
  "difficulty": 2, "type": "exploration", "scene": "@scenes/cavity_exploration.json",
  "instructions": {
    "en": "Explore the cavity with the explorer: touch the floor and each of the four walls (mesial, distal, buccal, lingual) lightly. Do not touch the gum. Keep the force under 1 N.",
    "de": "Tasten Sie die Kavität mit der Sonde ab: Berühren Sie den Boden und jede der vier Wände (mesial, distal, bukkal, lingual) leicht. Berühren Sie nicht das Zahnfleisch. Bleiben Sie unter 1 N.",
    "es": "Explore la cavidad con el explorador: toque suavemente el suelo y cada una de las cuatro paredes (mesial, distal, vestibular, lingual). No toque la encía. Mantenga la fuerza por debajo de 1 N.",
    "fr": "Explorez la cavité avec la sonde : touchez légèrement le plancher et chacune des quatre parois (mésiale, distale, vestibulaire, linguale). Ne touchez pas la gencive. Restez sous 1 N.",
    "zh_CN": "用探针探查窝洞：轻触洞底和四个洞壁（近中、远中、颊侧、舌侧）。不要触碰牙龈。力量保持在 1 N 以下。"},
  "force": CAV_FORCE, "time": {"target": 25, "limit": 90},
  "weights": {"coverage": 40, "force_band": 20, "overshoot": 15, "forbidden": 15, "time": 5, "smoothness": 5},
  "targets": [{"name": "floor", "shape": "surface", "object": "crown", "region": "floor", "min_force": 0.05, "dwell": 0.05}] +
    [{"name": name, "shape": "surface", "object": "crown", "region": "wall",
      "clip": {"min": r7(scl(lo, 1e-3)), "max": r7(scl(hi, 1e-3))}, "min_force": 0.05, "dwell": 0.05}
     for name, _, _, (lo, hi) in WALLS],
  "forbidden": [{"name": "gingiva", "shape": "surface", "object": "gingiva", "min_force": 0.02}]}
write('scenarios', 'cavity_exploration', cavity_scenario)

# =====================================================================================
# 2. periodontal_probing: the six sulcus sites with 0.20-0.25 N.
# =====================================================================================
SITES = sul['sites']
PROBE_L = 20.0  # mm, probe length (tip = ball centre 20 mm down the handle's -z)
# Probe axis tilt outward from the tooth axis (deg). The crown flares about 11 deg outward above
# the cervical margin while the root tapers 7.6 deg inward below it; at 10 deg (the demo script)
# the shank rests on the crown's height of contour and holds the ball out of the sulcus, 18 deg
# clears it at every site.
BETA = 18
GINGIVA_K = 100  # N/m, see the scene description
def site_pose(site):
  entry = mm(site['entry_m']); bottom = mm(site['bottom_m'])
  radial = unit([bottom[0], bottom[1], 0])
  up = add(scl([0, 0, 1], math.cos(math.radians(BETA))), scl(radial, math.sin(math.radians(BETA))))
  up_w = Rt(up); q = qbetween([0, 0, 1], up_w)
  d_w = Rt(site['direction'])
  # ball centre aimed BALL_OFFSET along the outward radial from the sulcus midline, 0.3 mm above
  # the entry along the site's direction; between sites the probe is lifted along its axis until
  # the tip is HIGH_Y above the occlusal reference (clear of the crown) and turned there
  tip0 = Rt(add(add(entry, scl(radial, BALL_OFFSET)), scl(site['direction'], -0.3)))
  stylus = lambda tip: add(tip, scl(up_w, PROBE_L))
  high_tip = add(tip0, scl(up_w, (HIGH_Y - tip0[1]) / up_w[1]))
  return q, d_w, stylus(tip0), stylus(high_tip)
def probe_site(site, force, hold_s):
  q, d_w, at_entry, high = site_pose(site)
  return [move(high, 0.8, q), move(at_entry, 0.8), press(d_w, force, PRESS_SPEED, hold_s, 4), move(high, 0.6)]
# The ball (0.25 mm radius) is wider than the 0.2 mm sulcus. Its centre must stay inside the gap
# (closer to the tooth than the gingiva's sulcular wall, 0.2 mm) or it meets the gingival crest
# from above and presses it down instead of sliding in (measured: the press then stops 0.8-1 mm
# below the entry at every site). Aiming the centre 0.12 mm toward the tooth from the midline
# (0.02 mm inside the tooth surface) keeps the ball on the tooth as a clinician walks a probe down
# the root: the tooth (1400 N/m) pushes it back against the hand (1000 N/m) and the probe
# (1841 N/m) to about 0.12-0.15 mm from the tooth (measured), inside the gap.
BALL_OFFSET = -0.12
HIGH_Y = 3.0  # mm
PROBE_F = 0.2  # N, the press regulates the axial component; |F| adds the lateral tooth/gingiva load
PRESS_SPEED = 2.0  # mm/s
q0, _, _, high0 = site_pose(SITES[0])
per_start = add(high0, [0, 10, 0])
good = []
for s in SITES: good += probe_site(s, PROBE_F, 1.5)
bad = []
for s in SITES:
  if s['name'] == 'DL': continue
  bad += probe_site(s, 0.5 if s["name"] == "B" else PROBE_F, 1.5)
write('scripts', 'periodontal_probing-good', script(
  "Good periodontal probing: the six sites MB, B, DB, DL, L, ML in turn. At each the probe axis is tilted "
  "%.0f deg outward from the tooth axis in the site's section plane (clears the crown's height of contour), "
  "the ball centre is aimed %.2f mm from the sulcus midline toward the tooth and 0.3 mm above the entry, and a "
  "press along the site's direction (sidecar) at %.0f mm/s walks the ball down the root surface until the axial "
  "probing force is %.2f N (|F| 0.21-0.24 N with the lateral tissue load: the clinical 20-25 g), held %.1f s "
  "while the depth is read. Between sites the probe rises along its axis to %.0f mm above the occlusal "
  "reference and turns there. Stylus = ball centre + 20 mm along the axis; rotations are the shortest turn of "
  "the handle's z onto the axis." % (BETA, -BALL_OFFSET, PRESS_SPEED, PROBE_F, 1.5, HIGH_Y),
  per_start, q0, good + [move(per_start, 0.8)]))
write('scripts', 'periodontal_probing-bad', script(
  "Bad periodontal probing: as the good script but skips the distolingual (DL) site and probes the buccal "
  "(B) site with 0.5 N (over the 0.35 N limit: the probe goes through the junctional epithelium and "
  "overestimates the depth).",
  per_start, q0, bad + [move(per_start, 0.8)]))
sp = json.load(open(OUT + 'scenes/sulcus_probe.json'))
sp["name"] = "periodontal_probing"
sp["description"] = ("Periodontal probing at six sites: the sulcus_probe scene (0.5 mm ball-ended probe, "
  "procedural premolar in gingiva, sulcus 0.2 mm wide, depths MB 2, B 1.5, DB 3, DL 2.5, L 1.5, ML 2 mm) with "
  "softer gingiva so the ball, wider than the sulcus, displaces the free gingiva: %d N/m, so the 0.3 mm the "
  "ball needs costs about 0.03 N laterally (free gingiva yields to a probe; the probing force is carried by the "
  "sulcus bottom, which the ball indents 0.5-1 mm at 0.2 N, of the order of the probe's penetration into the "
  "junctional epithelium). Damping 0.05 N s/m, sulcular-fluid friction 0.2/0.1. A stiffer virtual hand "
  "(1000 N/m, damping 8 N s/m) models the finger-rested pen grasp of probing: with the default 300 N/m the "
  "tooth's push moves the stylus 0.1-0.2 mm, more than the sulcus is wide. Passive at 1 kHz (far under the "
  "1480 N/m device limit)." % GINGIVA_K)
HAND_K = 1000
sp["device"] = json.loads(json.dumps(DEVICE)); sp["device"]["hand"] = {"stiffness": HAND_K, "damping": 8}
GINGIVA_MU = 0.2
sp["objects"][1]["contact"] = {"stiffness": GINGIVA_K, "damping": 0.05, "mu_static": GINGIVA_MU, "mu_dynamic": GINGIVA_MU / 2}
write('scenes', 'periodontal_probing', sp)
probing_scenario = {
  "schema": 1, "name": "periodontal_probing", "title": "Periodontal probing at six sites",
  "description": "Probe the gingival sulcus of a premolar at the six standard sites (MB, B, DB, DL, L, ML) and "
  "read the probing depth. The band 0.20-0.25 N is the clinical probing force (20-25 g; Hassell, Germann & "
  "Saxer 1973, Helv Odontol Acta 17: 38-42; the controlled-force probes use 0.2-0.25 N); above 0.35 N the "
  "probe passes through the junctional epithelium and overestimates the depth (Armitage, Svanberg & Löe 1977, "
  "J Clin Periodontol 4: 173-190). Sites, entries and directions come from the sidecar (tooth frame); the "
  "reference depth is the anatomy's sulcus depth. Time target 40 s, limit 120 s.",
  "difficulty": 3, "type": "probing", "scene": "@scenes/periodontal_probing.json",
  "instructions": {
    "en": "Probe the sulcus at the six sites (mesiobuccal, buccal, distobuccal, distolingual, lingual, mesiolingual). Walk the probe down to the bottom of each with 0.20-0.25 N and read the depth. Do not exceed 0.35 N.",
    "de": "Sondieren Sie den Sulkus an den sechs Stellen (mesiobukkal, bukkal, distobukkal, distolingual, lingual, mesiolingual). Führen Sie die Sonde mit 0,20-0,25 N bis zum Boden und lesen Sie die Tiefe ab. Überschreiten Sie 0,35 N nicht.",
    "es": "Sondee el surco en los seis sitios (mesiovestibular, vestibular, distovestibular, distolingual, lingual, mesiolingual). Lleve la sonda hasta el fondo de cada uno con 0,20-0,25 N y lea la profundidad. No supere 0,35 N.",
    "fr": "Sondez le sillon aux six sites (mésio-vestibulaire, vestibulaire, disto-vestibulaire, disto-lingual, lingual, mésio-lingual). Descendez la sonde jusqu'au fond de chacun avec 0,20-0,25 N et lisez la profondeur. Ne dépassez pas 0,35 N.",
    "zh_CN": "在六个位点（近中颊、颊、远中颊、远中舌、舌、近中舌）探查龈沟。以 0.20-0.25 N 的力将探针探到每个位点的沟底并读取深度。不要超过 0.35 N。"},
  "force": {"band": [0.2, 0.25], "limit": 0.35, "contact_threshold": 0.02},
  "time": {"target": 40, "limit": 120},
  "weights": {"coverage": 45, "force_band": 10, "overshoot": 20, "forbidden": 10, "time": 5, "smoothness": 10},
  "sites": [{"name": s['name'], "object": "tooth", "entry": r7(s['entry_m']), "direction": r6(s['direction']),
             "capture_radius": 0.001, "reference_depth": s['depth_m'], "min_depth": 0.0005} for s in SITES]}
write('scenarios', 'periodontal_probing', probing_scenario)

# =====================================================================================
# 3. canal_negotiation: NiTi 25/.02 file to working length along the canal centreline.
# =====================================================================================
FILE_L = 25.0
WL = can['working_length_m'] * 1e3
orifice_d = -can['orifice_m'][2] * 1e3
def file_stylus(d): return [0, FILE_L - d, 0]  # tip d mm below the occlusal reference (canal_niti frame)
# Scripts start and end with the file tip at the occlusal reference (the path's first point, on
# its axis) so that no sample lies far from the path outside the tooth.
canal_start = file_stylus(0)
# The straight rest file meets the curve's outer wall from about 19 mm; the file's last 3 mm are far
# stiffer than the 1400 N/m wall, so pushed deeper than about 20 mm (stylus axis) the tip leaves the
# canal through the outer wall (measured: at 20.6 mm the tip ends 0.8 mm off the centreline) instead
# of bending into the last degrees of the curve. The good script stops at 20.0 mm: 19.6 mm of
# centreline reached within 0.46 mm of it, inside the 1 mm working-length tolerance.
CANAL_GOOD_D = 20.0
good = [move(file_stylus(orifice_d - 1), 1.0),
        move(file_stylus(WL - 3.0), 5.0, interpolation="linear"),
        move(file_stylus(CANAL_GOOD_D), 4.0, interpolation="linear"),
        hold(0.5), move(canal_start, 2.0)]
# Bad: rushes in, stops 4.5 mm short of working length and levers the handle sideways (+x) until
# the stylus feels 2.5 N, bending the file against the canal walls (ledging, separation risk); the
# reaction's axial part passes the apical limit too.
CANAL_BAD_D = 16.0
bad = [move(file_stylus(orifice_d - 1), 0.5),
       move(file_stylus(CANAL_BAD_D), 0.6, interpolation="linear"),
       press([1, 0, 0], 2.5, 5, 0.5, 2), move(file_stylus(CANAL_BAD_D), 0.5), move(canal_start, 1.0)]
write('scripts', 'canal_negotiation-good', script(
  "Good canal negotiation: stylus vertical (handle -z = world -y, down the canal axis); the file tip d mm below "
  "the occlusal reference needs the stylus at y = 25 - d mm. To 1 mm above the orifice (d = %.1f), slowly down "
  "the straight canal to d = %.1f (5 s, 2.3 mm/s) and on into the 30 deg curve to d = %.1f (4 s, 0.6 mm/s), hold "
  "0.5 s, withdraw to the occlusal reference. Deeper than about 20 mm the simulated file leaves the canal through the curve's outer wall "
  "(the 1400 N/m wall cannot bend its stiff tip), so it stops within the 1 mm working-length tolerance."
  % (orifice_d - 1, WL - 3.0, CANAL_GOOD_D), canal_start, QV, good))
write('scripts', 'canal_negotiation-bad', script(
  "Bad canal negotiation: rushes down the canal to d = %.1f mm in 0.6 s (15 mm/s), 4.5 mm short of working "
  "length, and levers the handle sideways (+x) at 5 mm/s until the stylus feels 2.5 N (over the 2 N limit; the "
  "axial part of the reaction passes the 1.2 N apical limit), holds 0.5 s, withdraws." % CANAL_BAD_D,
  canal_start, QV, bad))
canal_scenario = {
  "schema": 1, "name": "canal_negotiation", "title": "Canal negotiation with a NiTi 25/.02 file",
  "description": "Negotiate a 30 deg curved canal of a premolar to working length (20.5 mm from the occlusal "
  "reference along the canal centreline) with an ISO 25/.02 NiTi file, following the canal. Apical force is "
  "penalised over 1.2 N: NiTi files are advanced with light apical pressure, and a file forced into a curve "
  "binds, which risks torsional separation, ledging and transportation; 1.2 N is a conservative threshold of "
  "the order of the apical forces reported in in-vitro rotary shaping (a few newtons), a teaching limit rather "
  "than a failure load. The tip should stay within 0.6 mm of the centreline (the canal's radius is 0.4 mm at "
  "the orifice, 0.15 mm apically). Working length counts within 1 mm short of it (the apical constriction lies "
  "0.5-1 mm from the foramen; also the simulated 1400 N/m wall cannot bend the file's stiff tip into the last "
  "degrees of the curve). Band 0.02-1.0 N, limit 2.0 N on the whole handle force. Time target 20 s, limit 90 s.",
  "difficulty": 4, "type": "canal", "scene": "@scenes/canal_niti.json",
  "instructions": {
    "en": "Advance the file slowly down the canal to the working length (20.5 mm). Let it follow the curve; do not force it (apical force under 1.2 N).",
    "de": "Schieben Sie die Feile langsam im Kanal bis zur Arbeitslänge (20,5 mm) vor. Lassen Sie sie der Krümmung folgen; nicht forcieren (apikale Kraft unter 1,2 N).",
    "es": "Avance la lima lentamente por el conducto hasta la longitud de trabajo (20,5 mm). Deje que siga la curva; no la fuerce (fuerza apical por debajo de 1,2 N).",
    "fr": "Avancez lentement la lime dans le canal jusqu'à la longueur de travail (20,5 mm). Laissez-la suivre la courbure ; ne forcez pas (force apicale sous 1,2 N).",
    "zh_CN": "将锉沿根管缓慢推进至工作长度（20.5 mm）。让它顺着弯曲前进，不要用力（根尖向力小于 1.2 N）。"},
  "force": {"band": [0.02, 1.0], "limit": 2.0, "apical_limit": 1.2, "contact_threshold": 0.02},
  "time": {"target": 20, "limit": 90},
  "weights": {"coverage": 45, "force_band": 10, "overshoot": 20, "forbidden": 0, "time": 5, "path": 10, "smoothness": 10},
  "path": {"object": "tooth", "points": [r7(p) for p in can['centreline_m']], "deviation_limit": 0.0006,
           "working_length": can['working_length_m'], "working_length_tolerance": 0.001}}
write('scenarios', 'canal_negotiation', canal_scenario)

# =====================================================================================
# 4. vessel_navigation: guidewire to the target without exceeding the wall-force limit.
# =====================================================================================
VPOS = [-20.0, 0, -10.0]
WIRE_L = 60.0
TGT_ARC = ves['target_arc_length_m'] * 1e3
# The scene's wire has an angled tip (its last TIP_LEN mm bent TIP_DEG toward the handle's +x, as
# angled hydrophilic wires are shaped): a straight 60 mm wire clamped at the stylus cannot follow
# the 90 deg bend without pressing its tip 1-2 mm into the 300 N/m wall (measured with the
# vessel_probe wire: 0.56 N and still 5 mm from the target; a 1000 N/m wall only raises the
# force). The good script enters along the entry segment's -x side with the tip turned toward the
# bend (+x), so the tip leads the wire around it.
TIP_LEN = 8; TIP_DEG = 30
TIP_X = TIP_LEN * math.sin(math.radians(TIP_DEG)); TIP_DZ = (WIRE_L - TIP_LEN) + TIP_LEN * math.cos(math.radians(TIP_DEG))
AXIS_X = VPOS[0] - 2.0
def angled_stylus(s): return [AXIS_X, 0, VPOS[2] + TIP_DZ - s]  # tip s mm past the entry plane
V_GOOD_S = 46
# Scripts start and end with the tip in the entry plane (the path's first point), 2 mm off centre.
good = [move(angled_stylus(3), 1.0),
        move(angled_stylus(V_GOOD_S), 8.0, interpolation="linear"), hold(0.5), move(angled_stylus(0), 3.0)]
# Bad: the wire turned 180 deg about its axis (the angled tip points away from the bend, into the
# outer wall), entering on the +x side, pushed on at 10 mm/s until the stylus feels 1 N.
QBAD = [0, 0, 0, 1]
BAD_X = VPOS[0] + 2.0
def wrong_stylus(s): return [BAD_X, 0, VPOS[2] + TIP_DZ - s]
bad = [move(wrong_stylus(3), 0.8),
       move(wrong_stylus(30), 2.0, interpolation="linear"),
       press([0, 0, -1], 1.2, 10, 0.3, 2), move(wrong_stylus(0), 1.5)]
write('scripts', 'vessel_navigation-good', script(
  "Good navigation with the angled-tip wire: stylus at rest orientation (the wire along -z, the vessel's entry "
  "axis, its %.0f mm tip angled %.0f deg toward +x, the bend's side); the shaft runs 2 mm to the -x side of the "
  "entry centre (-20, 0, -10) mm, so a tip s mm past the entry plane needs the stylus at (%.1f, 0, -10 + %.3f - "
  "s). Start with the tip in the entry plane, enter 3 mm, advance steadily (8 s, 5.4 mm/s) to s = %.0f mm, the tip leading the wire around the 90 deg "
  "bend to the target %.0f mm along the centreline, hold 0.5 s, withdraw."
  % (TIP_LEN, TIP_DEG, AXIS_X, TIP_DZ, V_GOOD_S, TGT_ARC), angled_stylus(0), [1, 0, 0, 0], good))
write('scripts', 'vessel_navigation-bad', script(
  "Bad navigation: the wire turned 180 deg about its axis (the angled tip points to -x, away from the bend, "
  "into the outer wall), 2 mm to the +x side of the entry centre, starting with the tip in the entry plane; advanced to s = 30 mm, then pushed along -z at 10 mm/s "
  "until the stylus feels 1.2 N (over the 0.5 N wall-force limit), held 0.3 s and withdrawn: the tip digs into "
  "the outer wall of the bend and never reaches the target.", wrong_stylus(0), QBAD, bad))
vessel_scenario = {
  "schema": 1, "name": "vessel_navigation", "title": "Guidewire navigation to a target",
  "description": "Advance a 0.035 in NiTi guidewire through a curved vessel (lumen 5 mm, 90 deg bend on 25 mm) "
  "with an angled tip to the target on the centreline 45 mm from the entry (the sidecar's target_m, vessel "
  "frame; a 3 mm sphere: the lumen's 2.5 mm radius plus the 0.5 mm a wire riding the outer wall of a bend "
  "indents the soft wall), without pressing the wall over 0.5 N: a wire that follows the lumen loads it with a "
  "few tenths of a newton, while forces approaching a newton at a wire tip are where vessel injury "
  "(dissection, perforation) becomes a concern in bench and simulator studies; 0.5 N is a conservative "
  "teaching limit. Band 0.02-0.3 N. Path: the tip should stay inside the vessel (deviation limit = the outer "
  "radius, 3.5 mm). Time target 15 s, limit 60 s.",
  "difficulty": 3, "type": "navigation", "scene": "@scenes/vessel_navigation.json",
  "instructions": {
    "en": "Advance the guidewire through the vessel to the target past the bend. Let the wire follow the curve; keep the wall force under 0.5 N.",
    "de": "Schieben Sie den Führungsdraht durch das Gefäß bis zum Ziel hinter der Krümmung vor. Lassen Sie den Draht der Krümmung folgen; Wandkraft unter 0,5 N.",
    "es": "Avance la guía por el vaso hasta el objetivo después de la curva. Deje que la guía siga la curva; mantenga la fuerza sobre la pared por debajo de 0,5 N.",
    "fr": "Avancez le guide dans le vaisseau jusqu'à la cible après la courbure. Laissez le guide suivre la courbe ; force sur la paroi sous 0,5 N.",
    "zh_CN": "将导丝沿血管推进，越过弯曲到达目标。让导丝顺着弯曲前进；对血管壁的力保持在 0.5 N 以下。"},
  "force": {"band": [0.02, 0.3], "limit": 0.5, "contact_threshold": 0.02},
  "time": {"target": 15, "limit": 60},
  "weights": {"coverage": 45, "force_band": 15, "overshoot": 20, "forbidden": 0, "time": 5, "path": 5, "smoothness": 10},
  "targets": [{"name": "target", "shape": "sphere", "object": "vessel", "probe": "tip",
               "center": r7(ves['target_m']), "radius": 0.003, "dwell": 0.1}],
  "path": {"object": "vessel", "points": [r7(p) for p in ves['centreline_m']], "deviation_limit": ves['outer_radius_m']}}
write('scenarios', 'vessel_navigation', vessel_scenario)
vp = json.load(open(OUT + 'scenes/vessel_probe.json'))
vp["name"] = "vessel_navigation"
vp["description"] = ("Guidewire navigation: the vessel_probe scene (procedural vessel: lumen 5 mm, wall 1 mm, 20 mm "
  "straight entry, 90 deg bend on 25 mm, target 45 mm along the centreline; wall 300 N/m, damping 0.1, friction "
  "of a hydrophilic wire 0.1/0.05; co-rotational) with an angled-tip wire: 0.035 in NiTi, 60 mm free length, "
  "its last %.0f mm bent %.0f deg toward the handle's +x (angled guidewires are shaped so; the tip is steered "
  "into a bend by turning the wire)." % (TIP_LEN, TIP_DEG))
VESSEL_K = 300
vp["objects"][0]["contact"]["stiffness"] = VESSEL_K
vp["instrument"] = {"rod": {"description": "0.035 in (0.889 mm) NiTi guidewire, 60 mm free length, angled tip",
  "shape": {"type": "polyline", "points": [[0, 0, 0], r7([0, 0, -(WIRE_L - TIP_LEN) * 1e-3]),
                                           r7([TIP_X * 1e-3, 0, -TIP_DZ * 1e-3])]},
  "section": {"radius": 0.0004445}, "material": {"preset": "niti"}, "elements": 30, "torsion": True}}
write('scenes', 'vessel_navigation', vp)
print('ok')
