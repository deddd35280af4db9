import csv,sys,statistics as s
base=sys.argv[2] if len(sys.argv)>2 else '/work/main/docs/experiments/V1-flight-options-fresh-worlds'
tot=[0,0];wins=0;rows=0;fails=[]
for w in ['paper-202','paper-303','paper-404','urban-202','urban-303','urban-404']:
  B=[r for r in csv.DictReader(open(f'{base}/{w}/runs.csv')) if r['solver'].endswith('path_exact=14')]
  N=list(csv.DictReader(open(f'{sys.argv[1]}/{w}/runs.csv')))
  for K in ('10','20','30','40'):
    b=[float(r['mission_time_s']) for r in B if r['K']==K and r['success']=='1']
    n=[float(r['mission_time_s']) for r in N if r['K']==K and r['success']=='1']
    mb,mn=s.mean(b),s.mean(n); tot[0]+=mb; tot[1]+=mn; rows+=1; wins+=mn<mb
    print(f"{w} K={K}: shipped {mb:.1f} ({len(b)}) new {mn:.1f} ({len(n)})")
print(f"sum shipped {tot[0]:.1f} new {tot[1]:.1f}; new faster at {wins}/{rows}")
