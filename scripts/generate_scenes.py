# Generates assets/scenes/*.json and assets/scripts/*.json (the shipped scenes and their demo stylus
# scripts) from the procedural anatomy sidecars; each script description shows its arithmetic.
import json, math, os
import sys
# usage: python3 scripts/generate_scenes.py [ANATOMY_DIR] [ASSET_DIR]  (defaults: build/assets/anatomy/ assets/)
A=(sys.argv[1].rstrip('/')+'/') if len(sys.argv)>1 else 'build/assets/anatomy/'
OUT=(sys.argv[2].rstrip('/')+'/') if len(sys.argv)>2 else 'assets/'
os.makedirs(OUT+'scenes',exist_ok=True); os.makedirs(OUT+'scripts',exist_ok=True)
mol=json.load(open(A+'molar_crown.json')); can=json.load(open(A+'canal_tooth.json'))
sul=json.load(open(A+'sulcus.json')); ves=json.load(open(A+'vessel.json'))
s2=math.sqrt(0.5)
def r6(v): return [round(x,6) for x in v]
def r4(v): return [round(x,4)+0.0 for x in v]
def mm(v): return [x*1e3 for x in v]
# tooth frame (z up) -> device frame (y up, buccal +y -> toward the user +z): x->-x, y->z, z->y
QT=[0,0,s2,s2]
def Rt(p): return [-p[0],p[2],p[1]]
def quat_x(deg):
  h=math.radians(deg)/2; return [math.cos(h),math.sin(h),0,0]
def Rx(deg,p):
  c=math.cos(math.radians(deg)); s=math.sin(math.radians(deg))
  return [p[0], c*p[1]-s*p[2], s*p[1]+c*p[2]]
def add(a,b): return [x+y for x,y in zip(a,b)]
def sub(a,b): return [x-y for x,y in zip(a,b)]
def scl(a,k): return [x*k for x in a]
PHANTOM={"type":"simulated",
 "limits":{"workspace_min":[-0.08,-0.06,-0.06],"workspace_max":[0.08,0.06,0.06],
  "peak_force":7.9,"continuous_force":1.75,"max_stiffness":1480,"nominal_rate_hz":1000,
  "position_resolution":2.3e-5},
 "hand":{"stiffness":300,"damping":4}}
import re
def clean(o):
  if isinstance(o,float):
    if o==0: return 0
    if o==int(o) and abs(o)<1e6: return int(o)
    return o
  if isinstance(o,list): return [clean(x) for x in o]
  if isinstance(o,dict): return {k:clean(v) for k,v in o.items()}
  return o
def dumps(o):
  t=json.dumps(clean(o),indent=2)
  num=r'-?[0-9][0-9.e+-]*'
  t=re.sub(r'\[\s*('+num+r'(?:,\s*'+num+r')*)\s*\]', lambda m:'['+re.sub(r',\s*',', ',m.group(1))+']', t)
  arr=r'\[[^\[\]\n]*\]'
  t=re.sub(r'\[\s*('+arr+r'(?:,\s*'+arr+r')*)\s*\]', lambda m:'['+re.sub(r'\],\s*\[','], [',m.group(1))+']', t)
  return t+'\n'
def write(name,scene,script):
  open(OUT+'scenes/'+name+'.json','w').write(dumps(scene))
  open(OUT+'scripts/'+name+'.json','w').write(dumps(script))

# ---------- cavity_molar ----------
# explorer hook tip in the handle frame (mm): second bend end + 2 mm point
end2=[3+3*math.sin(2*math.pi/3),0,-17-3*(1-math.cos(2*math.pi/3))]
tip_h=add(end2,scl([-0.5,0,-math.sqrt(0.75)],2.0))
mol_pos=[0,-5.0,0]  # mm: crown base 5 mm below the origin, fossa near it
floor_w=mol['floor_z_m']*1e3+mol_pos[1]
QS=quat_x(-90)  # stylus: handle -z -> world -y (pointing down)
tip_w_rel=Rx(-90,tip_h)
tip_target=[0,floor_w+0.05,0]
contact=sub(tip_target,tip_w_rel)
start=add(contact,[0,15,0]); approach=add(contact,[0,2,0])
write('cavity_molar',{
 "schema":1,"name":"cavity_molar","default":True,
 "description":"Occlusal cavity exploration: a #23 shepherd's hook explorer on the procedural molar crown (4 x 3 mm cavity, floor 2 mm below the fossa). Crown frame z-up turned to the device's y-up (buccal toward the user), base 5 mm below the workspace origin so the fossa is near it. Enamel is effectively rigid; its contact stiffness is 1400 N/m, just under the PHANToM Desktop's 1480 N/m passive limit at 1 kHz, with little damping (0.02 N s/m: passivity leaves b - K T/2 = 0.04 N s/m), steel-on-enamel friction 0.2/0.15.",
 "instrument":{"preset":"dental_explorer","mount":{"position":[0,0,0],"rotation":[1,0,0,0]}},
 "objects":[{"name":"crown","mesh":"@anatomy/molar_crown.stl","units":"mm",
   "pose":{"position":r6(scl(mol_pos,1e-3)),"rotation":QT},
   "contact":{"stiffness":1400,"damping":0.02,"mu_static":0.2,"mu_dynamic":0.15}}],
 "device":PHANTOM,"servo":{"rate_hz":1000},
 "simulation":{"model":"linear","solver":"block_cholesky","collide_every":1,"margin":0.0001,
   "max_contacts":256,"scheme":"implicit","tangential_stiffness_ratio":1.0,
   "filter":{"type":"critically_damped","natural_frequency_hz":30}}},
 {"schema":1,
 "description":"Explorer into the cavity onto its floor, press 0.5 N, slide 1.6 mm across the floor at 0.3 N, retract. Stylus held vertical (rotation -90 deg about x: handle -z points down, world -y). The hook's point is at (%.3f, 0, %.3f) mm in the handle frame (14 mm shank, bends of 90 and 120 deg on 3 mm, 2 mm point), i.e. %s mm below-and-beside the stylus; the contact pose puts it 0.05 mm above the floor (floor_z_m %.4f mm - 5 mm pose = %.4f mm world), centred on the cavity: stylus = tip target - R tip_handle. Start 15 mm above."%(tip_h[0],tip_h[2],r4(tip_w_rel),mol['floor_z_m']*1e3,floor_w),
 "units":"mm","start":{"position":r4(start),"rotation":r6(QS)},
 "segments":[
  {"type":"move","to":r4(approach),"duration":1.0,"interpolation":"smooth"},
  {"type":"move","to":r4(contact),"duration":0.5,"interpolation":"smooth"},
  {"type":"press","direction":[0,-1,0],"force":0.5,"speed":2,"hold":0.5,"timeout":3},
  {"type":"slide","path":[r4(add(contact,[0,0,-0.8])),r4(add(contact,[0,0,0.8]))],"speed":2,"force":0.3,"direction":[0,-1,0]},
  {"type":"move","to":r4(start),"duration":1.0,"interpolation":"smooth"}]})

# ---------- canal_niti ----------
L=25.0
orifice_d=-can['orifice_m'][2]*1e3; wl=can['working_length_m']*1e3
def file_stylus(d): return [0,L-d,0]
start=file_stylus(-5); above=file_stylus(orifice_d-1); deep=file_stylus(wl-1.0)
write('canal_niti',{
 "schema":1,"name":"canal_niti",
 "description":"Root-canal negotiation: a NiTi ISO 25/.02 file (25 mm) in the procedural premolar with a 30 deg curved canal (orifice 7 mm below the occlusal reference, working length 20.5 mm, curve from 17.1 mm on a 6 mm radius). Tooth frame z-up turned to the device's y-up, occlusal reference at the workspace origin. Dentin contact 1400 N/m (under the 1480 N/m passive limit at 1 kHz), damping 0.02 N s/m, irrigated-canal friction 0.1/0.08. Co-rotational: the file bends through the curve.",
 "instrument":{"preset":"niti_file_25_02"},
 "objects":[{"name":"tooth","mesh":"@anatomy/canal_tooth.stl","units":"mm",
   "pose":{"position":[0,0,0],"rotation":QT},
   "contact":{"stiffness":1400,"damping":0.02,"mu_static":0.1,"mu_dynamic":0.08}}],
 "device":PHANTOM,"servo":{"rate_hz":1000},
 "simulation":{"model":"corotational","collide_every":1,"newton_iterations":2,"refactor_every":1,
   "margin":0.0001,"max_contacts":256,"filter":{"type":"critically_damped","natural_frequency_hz":30}}},
 {"schema":1,
 "description":"File down the canal: stylus vertical (rotation -90 deg about x: handle -z = world -y = down the canal axis), so the file tip is 25 mm below the stylus and tip depth d below the occlusal reference needs the stylus at y = 25 - d mm. Start with the tip 5 mm above the tooth, to 1 mm above the orifice (d = %.1f), slowly down the straight canal to 1 mm short of working length (d = %.1f; the straight rest file meets the curve's outer wall there), press apically with 0.5 N, hold, retract."%(orifice_d-1,wl-1),
 "units":"mm","start":{"position":r4(start),"rotation":r6(QS)},
 "segments":[
  {"type":"move","to":r4(above),"duration":1.0,"interpolation":"smooth"},
  {"type":"move","to":r4(deep),"duration":4.0,"interpolation":"linear"},
  {"type":"press","direction":[0,-1,0],"force":0.5,"speed":0.5,"hold":1.0,"timeout":3},
  {"type":"move","to":r4(start),"duration":2.0,"interpolation":"smooth"}]})

# ---------- sulcus_probe ----------
site=[s for s in sul['sites'] if s['name']=='B'][0]
bottom=mm(site['bottom_m'])
radial=[bottom[0],bottom[1],0]; n=math.hypot(*radial); radial=[x/n for x in radial]
beta=10.0  # probe axis tilt from the tooth axis, outward (deg)
up=add(scl([0,0,1],math.cos(math.radians(beta))),scl(radial,math.sin(math.radians(beta))))
# tip node: 0.15 mm out of the sulcus midline (ball against the tooth), 0.1 mm above the bottom
tip_t=add(add(bottom,scl(radial,0.12)),[0,0,0.1])
tip_w=Rt(tip_t); up_w=Rt(up)
theta=-math.degrees(math.atan2(up_w[1],up_w[2]))  # Rx(theta) ez = up_w
assert abs(Rx(theta,[0,0,1])[1]-up_w[1])<1e-9
QP=quat_x(theta)
PL=20.0
contact=add(tip_w,scl(up_w,PL))
entry_w=Rt(mm(site['entry_m']))
approach=add(add(entry_w,scl(up_w,2.0)),scl(up_w,PL))
start=add(contact,scl(up_w,15))
write('sulcus_probe',{
 "schema":1,"name":"sulcus_probe",
 "description":"Periodontal probing: a 0.5 mm ball-ended probe in the gingival sulcus (0.2 mm wide; depths MB 2, B 1.5, DB 3, DL 2.5, L 1.5, ML 2 mm) of the procedural premolar in its gingiva. Tooth frame z-up turned to the device's y-up with the buccal side toward the user, occlusal reference at the workspace origin. Enamel/root 1400 N/m (under the 1480 N/m passive limit at 1 kHz); gingiva 300 N/m, much softer, so the 0.25 N clinical probing force displaces it by about 0.8 mm, of the order of the probe's penetration into the junctional epithelium; wet-tissue friction 0.3/0.2.",
 "instrument":{"preset":"periodontal_probe"},
 "objects":[
  {"name":"tooth","mesh":"@anatomy/sulcus_tooth.stl","units":"mm","pose":{"position":[0,0,0],"rotation":QT},
   "contact":{"stiffness":1400,"damping":0.02,"mu_static":0.2,"mu_dynamic":0.15}},
  {"name":"gingiva","mesh":"@anatomy/sulcus_gingiva.stl","units":"mm","pose":{"position":[0,0,0],"rotation":QT},
   "contact":{"stiffness":300,"damping":0.1,"mu_static":0.3,"mu_dynamic":0.2}}],
 "device":PHANTOM,"servo":{"rate_hz":1000},
 "simulation":{"model":"linear","collide_every":1,"margin":0.0001,"max_contacts":256,
   "filter":{"type":"critically_damped","natural_frequency_hz":30}}},
 {"schema":1,
 "description":"Probe the buccal (B) site: the 20 mm straight probe's axis is tilted %.0f deg outward from the tooth axis (the site's sulcus direction is %.1f deg; the extra tilt clears the crown's height of contour), tip 0.12 mm out of the sulcus midline (the 0.25 mm ball then rests on the tooth surface, 0.1 mm from the midline, and displaces the soft gingiva) and 0.1 mm above the site's bottom_m (%s mm, tooth frame); stylus = tip + 20 mm along the axis, rotation %.1f deg about x. Start 15 mm up the axis, to 2 mm above the entry, into the sulcus, press 0.25 N (the clinical 25 g) along the axis, hold 1 s, retract."%(beta,math.degrees(math.acos(-site['direction'][2])),r4(bottom),theta),
 "units":"mm","start":{"position":r4(start),"rotation":r6(QP)},
 "segments":[
  {"type":"move","to":r4(approach),"duration":1.0,"interpolation":"smooth"},
  {"type":"move","to":r4(contact),"duration":1.0,"interpolation":"smooth"},
  {"type":"press","direction":r6(scl(up_w,-1)),"force":0.25,"speed":1,"hold":1.0,"timeout":3},
  {"type":"move","to":r4(approach),"duration":0.5,"interpolation":"smooth"},
  {"type":"move","to":r4(start),"duration":1.0,"interpolation":"smooth"}]})

# ---------- vessel_probe ----------
# vessel frame (x entry axis, bend toward +y, z normal) -> world: x->-z, y->x, z->-y
# R = [[0,1,0],[0,0,-1],[-1,0,0]]
R=[[0,1,0],[0,0,-1],[-1,0,0]]
tr=R[0][0]+R[1][1]+R[2][2]; w=math.sqrt(1+tr)/2
QV=[w,(R[2][1]-R[1][2])/(4*w),(R[0][2]-R[2][0])/(4*w),(R[1][0]-R[0][1])/(4*w)]
vpos=[-20.0,0,-10.0]
WL=60.0
entry=add(vpos,[0,0,0])
def wire_stylus(inside): return add(entry,[0,0,WL-inside])
start=wire_stylus(-5); inn=wire_stylus(5); deep=wire_stylus(40)
write('vessel_probe',{
 "schema":1,"name":"vessel_probe",
 "description":"Guidewire navigation: a 0.035 in NiTi wire (60 mm free length) into the procedural vessel (lumen 5 mm, wall 1 mm, 20 mm straight entry, 90 deg bend on 25 mm, target on the centreline 45 mm from the entry). Vessel frame turned so its entry axis points along the device's -z (away from the user, the direction the stylus points at rest) and the bend lies in the horizontal plane toward +x; entry centre at (-20, 0, -10) mm so the whole vessel (z -10 to -58.5 mm) is inside the PHANToM Desktop workspace. Vessel wall 300 N/m (soft tissue, well under the 1480 N/m passive limit), damping 0.1, low friction of a hydrophilic wire 0.1/0.05. Co-rotational: the wire bends around the curve.",
 "instrument":{"preset":"surgical_probe"},
 "objects":[{"name":"vessel","mesh":"@anatomy/vessel.stl","units":"mm",
   "pose":{"position":r6(scl(vpos,1e-3)),"rotation":r6(QV)},
   "contact":{"stiffness":300,"damping":0.1,"mu_static":0.1,"mu_dynamic":0.05}}],
 "device":PHANTOM,"servo":{"rate_hz":1000},
 "simulation":{"model":"corotational","collide_every":1,"newton_iterations":2,"refactor_every":1,
   "margin":0.0001,"max_contacts":256,"filter":{"type":"critically_damped","natural_frequency_hz":30}}},
 {"schema":1,
 "description":"Guidewire in: stylus at rest orientation (identity: the wire points along -z, the vessel's entry axis), so a wire tip s mm inside the entry (-20, 0, -10) needs the stylus at (-20, 0, -10 + 60 - s). Start with the tip 5 mm outside, enter 5 mm, advance to 40 mm (the straight rest wire meets the bend's outer wall from about 30 mm; the real wire bends along it toward the target at 45 mm), push with 0.3 N, hold, withdraw.",
 "units":"mm","start":{"position":r4(start),"rotation":[1,0,0,0]},
 "segments":[
  {"type":"move","to":r4(inn),"duration":1.0,"interpolation":"smooth"},
  {"type":"move","to":r4(deep),"duration":5.0,"interpolation":"linear"},
  {"type":"press","direction":[0,0,-1],"force":0.3,"speed":3,"hold":1.0,"timeout":4},
  {"type":"move","to":r4(start),"duration":3.0,"interpolation":"smooth"}]})
print('ok', tip_h, tip_w_rel, QV, theta)
