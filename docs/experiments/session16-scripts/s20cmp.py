import csv,sys,os,statistics as s
d='/work/main/docs/experiments/S20-general-lookahead-30k'; sd=sys.argv[1]
os.makedirs('/tmp/s20v/'+sd,exist_ok=True)
# 13 rows: arrange as ratio.py expects
import subprocess
for a,b in [('paper','paper-worlds-s'),('paper-101','paper-seed101-s'),('urban-101','urban-seed101-s')]:
  t=f'/tmp/s20v/{sd}/{a}'
  if not os.path.exists(t): os.symlink(f'{d}/{b}{sd}',t)
  for c,cc in [('paper','paper'),('urban','urban')]:
    for x in ('202','303','404'):
      t=f'/tmp/s20v/{sd}/{c}-{x}'
      if not os.path.exists(t): os.symlink(f'{d}/v1-{c}-{x}-s{sd}',t)
print(subprocess.run(['python3','/work/runs/ratio.py',f'/tmp/s20v/{sd}'],capture_output=True,text=True).stdout)
print(subprocess.run(['python3','/work/runs/v1cmp.py',f'/tmp/s20v/{sd}'],capture_output=True,text=True).stdout)
