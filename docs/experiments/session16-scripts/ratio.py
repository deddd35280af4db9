import csv,sys,statistics as s
ref={'paper':'results/general/paper-seed1','paper-101':'results/general/paper-seed101','urban-101':'results/general/urban-seed101'}
out=[];tot=0;ok=0;rows=0
for w,rd in ref.items():
  pw={}
  for r in csv.DictReader(open('/work/main/'+rd+'/runs.csv')):
    if r['solver'].startswith('ddpg:models_dir') and r['success']=='1': pw.setdefault(r['K'],[]).append(float(r['mission_time_s']))
  try: R=list(csv.DictReader(open(sys.argv[1]+'/'+w+'/runs.csv')))
  except Exception as e: print(w,e); continue
  for K in sorted(set(r['K'] for r in R),key=int):
    t=[float(r['mission_time_s']) for r in R if r['K']==K and r['success']=='1']
    n=len(t); m=s.mean(t); ratio=m/s.mean(pw[K]); tot+=m; rows+=1
    good = n>=24 and ratio<=1.10; ok+=good
    out.append(f"{w} K={K}: {m:.1f} ({n}/25) x{ratio:.3f}{'' if good else ' MISS'}")
print('\n'.join(out)); print(f"sum {tot:.1f}  rows ok {ok}/{rows}")
