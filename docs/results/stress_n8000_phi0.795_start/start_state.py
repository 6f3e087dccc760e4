import h5py, sys, glob, numpy as np
for f in sorted(sum([glob.glob(a) for a in sys.argv[1:]], [])):
    h = h5py.File(f); g = h[list(h.keys())[0]]
    z = g['z'][:]; gd = g['gamma_dot'][:]; t = g['t'][:]
    print(f.split('/')[-3], f.split('/')[-1], 'start_rate', g.attrs.get('start_rate'), 'z[0..10]', round(float(z[:10].mean()),3), 'gd[0..10] %.2e' % gd[:10].mean(), 'z first 1000: %.3f' % z[t<1000].mean(), 'jammed', g.attrs['jammed'], 'tau %.0f' % g.attrs['tau_jam'], 'flow %.3e' % g.attrs['gamma_dot_flow'])
