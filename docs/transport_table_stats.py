# Per-group relative standard errors of T in a cloudref transport table (.ctt).
# Usage: python3 docs/transport_table_stats.py data/transport.ctt   (no dependencies)
import struct, json, sys, array
b=open(sys.argv[1],'rb').read()
hl=struct.unpack('<I',b[12:16])[0]; h=json.loads(b[16:16+hl]); p=16+hl
nc,nv=struct.unpack('<QQ',b[p:p+16]); p+=16
cells=[struct.unpack('<BBQQ',b[p+18*i:p+18*i+18]) for i in range(nc)]; p+=18*nc
v=struct.unpack('<%df'%nv,b[p:p+4*nv]); p+=4*nv
s=struct.unpack('<%de'%nv,b[p:p+2*nv])
print(h['phase_id'], 'f =',h['truncation'])
print("paths", sorted(set(c[2] for c in cells)), "events %.3e"%sum(c[3] for c in cells), "converged", sum(c[1] for c in cells))
n=nv//36
tot=[sum(v[(i*9+g)*4] for g in range(9)) for i in range(n)]
TT=sum(tot)
for g in range(9):
    Ts=[v[(i*9+g)*4] for i in range(n)]; rs=[s[(i*9+g)*4] for i in range(n)]
    pos=sorted(r for t,r in zip(Ts,rs) if t>0)
    w=sum(Ts)
    wr=sum(t*r for t,r in zip(Ts,rs))/w
    # entries that matter: group T >= 1% of the entry's total
    imp=sorted(r for t,r,tt in zip(Ts,rs,tot) if tt>0 and t>=0.01*tt)
    print(h['groups'][g], "share %.3f"%(w/TT), "median rel se %.3f"%pos[len(pos)//2], "T-weighted rel se %.3f"%wr, "median rel se where >=1%% of total: %.3f (n=%d)"%(imp[len(imp)//2], len(imp)))
