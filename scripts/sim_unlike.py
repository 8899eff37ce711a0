# Simulated hand-held session of a sensor unlike the MPU-9150 (README, section 4b):
# random poses, white noise, optional AR(1) tremor, slow orientation wander of a hand,
# quantisation, and a per-axis offset
# per pose that the within-pose scatter does not show. Writes OUT (t,ax,ay,az) and
# OUT.truth.json (bias and matrix in the output unit). Needs numpy.
import numpy as np, sys, json, argparse
p = argparse.ArgumentParser()
p.add_argument('out'); p.add_argument('--seed', type=int, default=1)
p.add_argument('--noise', type=float, default=4e-3)   # g per sample
p.add_argument('--hold', type=float, default=3.0)
p.add_argument('--poses', type=int, default=16)
p.add_argument('--rate', type=float, default=100)
p.add_argument('--tremor', type=float, default=0.0)   # g, AR(1) low-passed
p.add_argument('--quant', type=float, default=0.0)    # g per LSB
p.add_argument('--offset', type=float, default=0.0)   # g per axis per pose, unseen by scatter
p.add_argument('--cross', type=float, default=0.01)   # cross-axis scale
p.add_argument('--unit', default='g')                 # g, ms2, counts
p.add_argument('--lsb', type=float, default=16384)
p.add_argument('--start_moving', type=int, default=0)
p.add_argument('--wander', type=float, default=0.0)  # deg rms, hand-held orientation wander (1 s time constant)
p.add_argument('--bias_scale', type=float, default=1.0)  # times the default bias (21, -13, 34 mg)
p.add_argument('--two_planes', type=int, default=0)   # 22 poses in the y-z and x-z planes, 0.9 % x-y coupling
a = p.parse_args()
rng = np.random.default_rng(a.seed)
b = np.array([0.021, -0.013, 0.034]) * a.bias_scale
C = rng.normal(size=(3,3))*a.cross; np.fill_diagonal(C, 0)
K = np.diag([1.012, 0.991, 1.018]) @ (np.eye(3)+C)
v = rng.normal(size=(a.poses,3)); D = list(v/np.linalg.norm(v,axis=1)[:,None])
if a.two_planes:
    K = np.array([[1.012, 0.003, -0.005], [0.006, 0.991, 0.007], [-0.008, 0.004, 1.018]])
    t = np.deg2rad(np.arange(0, 360, 30))
    D = [np.array([0, np.sin(x), np.cos(x)]) for x in t] + [np.array([np.sin(x), 0, np.cos(x)]) for x in t[1:] if abs(np.sin(x)) > 1e-9]
dt = 1/a.rate; t=0.0; rows=[]; tr=np.zeros(3); off=np.zeros(3)
rho = np.exp(-2*np.pi*8*dt)
def emit(f):
    global t, tr
    tr = rho*tr + np.sqrt(1-rho*rho)*rng.normal(size=3)*a.tremor
    x = b + K@f + tr + off + rng.normal(size=3)*a.noise
    if a.quant > 0: x = np.round(x/a.quant)*a.quant
    rows.append((t, *x)); t += dt
prev = D[0]
for i,d in enumerate(D):
    if i>0:
        n = int(1.5*a.rate)
        for k in range(n):
            s=(k+1)/n; w=(1-s)*prev+s*d; w/=np.linalg.norm(w)
            emit(w + rng.normal(size=3)*0.3*np.sin(np.pi*s))
    off = rng.normal(size=3)*a.offset
    hold = a.hold if not (i == 0 and a.start_moving) else 0.3
    wv = np.zeros(3); rw = np.exp(-dt/1.0)
    for k in range(int(hold*a.rate)):
        if a.wander > 0:
            wv = rw*wv + np.sqrt(1-rw*rw)*rng.normal(size=3)*np.deg2rad(a.wander)
            th = np.linalg.norm(wv)
            if th > 0:
                ax_ = wv/th; dd = d*np.cos(th) + np.cross(ax_, d)*np.sin(th) + ax_*np.dot(ax_, d)*(1-np.cos(th))
            else: dd = d
            emit(dd)
        else: emit(d)
    prev = d
scale = {'g':1.0, 'ms2':9.80665, 'counts':a.lsb}[a.unit]
with open(a.out,'w') as fh:
    fh.write("t,ax,ay,az\n")
    for r in rows:
        if a.unit == 'counts': fh.write("%.4f,%d,%d,%d\n"%(r[0], *[round(x*scale) for x in r[1:]]))
        else: fh.write("%.4f,%.7f,%.7f,%.7f\n"%(r[0], *[x*scale for x in r[1:]]))
json.dump({"b":(b*scale).tolist(),"K":(K*scale).tolist(),"poses":len(D)}, open(a.out+".truth.json","w"))
