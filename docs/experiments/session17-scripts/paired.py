import csv,math,sys
f=sys.argv[1]; base=sys.argv[2] if len(sys.argv)>2 else 'ompl'
d={}
for r in csv.DictReader(open(f)):
    d.setdefault((r['solver'],int(r['K'])),{})[int(r['realization'])]=r
for (s,K),rs in sorted(d.items()):
    if s==base: continue
    b=d.get((base,K))
    if not b: continue
    diffs=[float(rs[i]['mission_time_s'])-float(b[i]['mission_time_s']) for i in rs]
    n=len(diffs);m=sum(diffs)/n;sd=math.sqrt(sum((x-m)**2 for x in diffs)/(n-1))
    tt=[float(r['plan_s'])+float(r['act_s']) for r in rs.values()]
    tb=[float(r['plan_s'])+float(r['act_s']) for r in b.values()]
    print(f"{s[:80]:80s} K={K} n={n} diff {m:+.2f}±{sd/math.sqrt(n):.2f} faster {sum(x<-1e-6 for x in diffs)} slower {sum(x>1e-6 for x in diffs)} tmax {max(tt):.2f} (base {max(tb):.2f}) tmed {sorted(tt)[n//2]:.2f} (base {sorted(tb)[n//2]:.2f})")
