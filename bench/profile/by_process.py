#!/usr/bin/env python3
import subprocess, sys, collections
# CPU share of a run's processes by process and thread, with the kernel's share (leaf frame).
data = sys.argv[1]
out = subprocess.run(["perf","script","-i",data,"-F","comm,pid,tid,ip,dso"], capture_output=True, text=True).stdout
samples=[]; cur=None
for line in out.splitlines():
    if not line.strip():
        cur=None; continue
    if not line.startswith('\t') and not line.startswith(' '*8):
        parts=line.split()
        slash=[p for p in parts if '/' in p and p.split('/')[0].isdigit()]
        if not slash: continue
        i=parts.index(slash[0]); pid,tid=slash[0].split('/')
        cur=[" ".join(parts[:i]),pid,tid,None]; samples.append(cur)
    elif cur is not None and cur[3] is None:
        cur[3]='kernel' in line
threads=collections.defaultdict(set); main={}
for comm,pid,tid,k in samples:
    threads[pid].add(comm)
    if pid==tid: main[pid]=comm
def proc(pid):
    if pid in main: return main[pid]
    t=threads[pid]
    if t<= {'app-0','enclose-agent'}: return 'enclose-agent'
    return '?'+",".join(sorted(t))
by=collections.Counter(); byt=collections.Counter(); kern=collections.Counter()
for comm,pid,tid,k in samples:
    p=proc(pid)
    if p.startswith('enclose-agent'): p='enclose-agent'
    by[p]+=1; byt[(p,comm)]+=1
    if k: kern[p]+=1
run=sum(by[p] for p in ['enclose-world','enclose-agent','enclose-monitor'])
print(f"samples {len(samples)}; of the run (world, agents, monitor) {run}; kernel {100*sum(kern[p] for p in ['enclose-world','enclose-agent','enclose-monitor'])/run:.1f} % of the run")
for p in ['enclose-world','enclose-agent','enclose-monitor']:
    if by[p]:
        print(f"{p:16s} {100*by[p]/run:5.1f} % of the run; kernel {100*kern[p]/by[p]:4.1f} % of the process")
        for (pp,c),v in sorted(byt.items(), key=lambda x:-x[1]):
            if pp==p and v/run>0.005: print(f"    thread {c:14s} {100*v/run:5.1f} %")
others=[(p,v) for p,v in by.items() if p.startswith('?')]
if others: print("unattributed:", sorted(others,key=lambda x:-x[1])[:3])
