"""A whole-profile fit experiment (docs/stages.md, "global against Enskog"): the measured
disk-slice area fraction in W-wide bins from the floor up, against each EOS profile's
centre density convolved with the disk chord and bin-averaged, z0 = D/2 and the whole mass
fixed, T scanned over T_kin * exp(+-0.25) (101 values), weighted by 16-block errors.

    python3 docs/scripts/full_profile_fit.py FROSTBED STORE W RUN_PREFIX...

e.g. `python3 docs/scripts/full_profile_fit.py target/release/frostbed kq-data 1.0
set5-T0.60-s1 set5-T0.90-s1`. Prints chi^2 and T_fit/T_kin - 1 per model, then the
luding residuals of the last run. Needs polars and numpy.
"""
import polars as pl, numpy as np, glob, math, json, subprocess, sys
B = sys.argv[1]
STORE = sys.argv[2]
L=25.0; MU=40.0; TC=2.676476; DZ=0.05; W=float(sys.argv[3])
edges=np.arange(0,80+DZ/2,DZ); mids=0.5*(edges[1:]+edges[:-1])
offs=np.arange(-0.5+DZ/2,0.5,DZ); chord=2*np.sqrt(np.maximum(0.25-offs**2,0)); chord/=chord.sum()
nb=int(round(W/DZ))
def coarse(a): # average fine bins into W bins
    n=len(a)//nb; return a[:n*nb].reshape(n,nb).mean(axis=1)
cache={}
def model(T,eos):
    key=(round(T,6),eos)
    if key in cache: return cache[key]
    out=subprocess.run([B,'profile','--mu','40','--temperature',str(T),'--eos',eos,'--bin-width',str(DZ),'--z-max','80','--format','json'],capture_output=True,text=True)
    if out.returncode: cache[key]=None; return None
    d=json.loads(out.stdout); nu=np.zeros(len(mids))
    for r in d['rows']:
        k=int(round(r['z_lo']/DZ))
        if k<len(nu): nu[k]=r['nu_bin']
    area=np.convolve(nu,chord,mode='same')
    cache[key]=coarse(area); return cache[key]
for run in sys.argv[4:]:
    files=glob.glob(f'{STORE}/snapshots/run={run}*/*.parquet')
    df=pl.read_parquet(files,columns=['t','z','vx','vz'])
    ts=np.unique(df['t'].to_numpy()); ts=ts[ts>=np.quantile(ts,0.2)]
    d=df.filter(pl.col('t').is_in(ts))
    Tk=0.5*np.mean(d['vx'].to_numpy()**2+d['vz'].to_numpy()**2)
    blocks=np.array_split(ts,16); prof=[]
    for b in blocks:
        z=d.filter(pl.col('t').is_in(b))['z'].to_numpy()
        h=np.histogram(z,bins=edges)[0]/len(b)*(math.pi/4)/(L*DZ)
        prof.append(coarse(np.convolve(h,chord,mode='same')))
    prof=np.array(prof); y=prof.mean(0); se=prof.std(0,ddof=1)/4
    ok=se>0
    # window: from floor to where mean density > 0.01
    top=np.nonzero(y>0.01)[0].max()
    ok[top+1:]=False
    res={}
    for eos in ['luding','enskog','ideal']:
        best=(1e300,None)
        for T in Tk*np.exp(np.linspace(-0.25,0.25,101)):
            m=model(T,eos)
            if m is None: continue
            c2=np.sum(((y-m)[ok]/se[ok])**2)
            if c2<best[0]: best=(c2,T)
        res[eos]=best
    print(run, f'Tkin/Tc={Tk/TC:.3f} n={ok.sum()}', ' '.join(f"{e}: chi2={v[0]:.0f} T/Tk-1={v[1]/Tk-1 if v[1] else float('nan'):+.4f}" for e,v in res.items()),flush=True)
    m=model(res['luding'][1],'luding')
    for k in range(0,min(45,len(y))):
        print(f"  z={k*W+W/2:5.1f} y={y[k]:.4f} se={se[k]:.5f} m={m[k]:.4f} pull={(y[k]-m[k])/se[k] if se[k]>0 else 0:8.1f}")
