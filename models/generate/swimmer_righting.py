"""Hydrostatic righting check of the swimmer models (rigid straight body, numpy only; ~1 min).

For roll angles about the long axis from face-up (0 deg) to face-down (180 deg), the body is pitched to
its pitch equilibrium and the roll moment of buoyancy about the centre of mass is printed (N m;
negative = turns the wearer toward face-up).

    python models/generate/swimmer_righting.py
"""
import math
import os
import sys

import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import hydro, make_swimmer as S
def analyse(B, phis=(0,30,60,90,120,150,165,180)):
  m,vol,foam=S.masses(B)
  tm=0; c=np.zeros(3)
  for b in B:
    for g in b['geoms']:
      size,cc,q=S.geom_volume_center(g); v=hydro.primitive_volume(g[1],size); tm+=g[3]*v; c+=g[3]*v*(cc-B[0]['origin'])
  com=c/tm
  base=[]
  for b in B:
    for g in b['geoms']:
      size,cc,q=S.geom_volume_center(g); V,F=hydro.primitive_mesh(g[1],size,n=24); base.append((hydro.transform(V,cc-B[0]['origin'],q),F))
  def moments(q):
    R=hydro.quat_to_mat(q); ms=[(V@R.T,F) for V,F in base]
    dz=hydro.equilibrium_shift(ms,m/1025,lo=-3,hi=3,iters=40)
    v,cb=hydro.submerged_many([(V+[0,0,dz],F) for V,F in ms]); G=R@com+[0,0,dz]
    return (cb[1]-G[1])*m*9.81, -(cb[0]-G[0])*m*9.81
  out=[]
  for phi in phis:
    def q_of(th):
      q0=hydro.axis_angle_quat([0,1,0],-math.pi/2)
      q=hydro.quat_mul(hydro.axis_angle_quat([1,0,0],math.radians(phi)),q0)   # roll about long axis
      return hydro.quat_mul(hydro.axis_angle_quat([0,1,0],th),q)               # pitch in world
    lo,hi=-1.4,1.4
    mlo=moments(q_of(lo))[1]
    for _ in range(25):
      mid=(lo+hi)/2; mm=moments(q_of(mid))[1]
      if np.sign(mm)==np.sign(mlo): lo,mlo=mid,mm
      else: hi=mid
    th=(lo+hi)/2; Mx,My=moments(q_of(th))
    out.append(f"{phi}:{Mx:+.1f}(pitch {math.degrees(th):+.0f})")
  return ' '.join(out)
if __name__=='__main__':
  for j in (True,False): print('with jacket   ' if j else 'without jacket', analyse(S.build(j)))
