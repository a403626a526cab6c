#!/usr/bin/env python3
"""Writes the malformed-input corpus and each format's EXPECT (see README.md). Run it after
adding a case; commit what it writes."""
import os, json, struct
R=os.path.dirname(os.path.abspath(__file__))
def w(fmt, name, data):
    d=os.path.join(R,fmt); os.makedirs(d,exist_ok=True)
    mode='wb' if isinstance(data,bytes) else 'w'
    with open(os.path.join(d,name),mode) as f: f.write(data)
expect={}
def e(fmt,name,data,sub,cmd='*',more=None):
    w(fmt,name,data); expect.setdefault(fmt,[]).append((name,cmd,sub))
    for c,s in (more or {}).items(): expect[fmt].append((name,c,s))
BIN=b'\x89PNG\r\n\x1a\n\xff\xfe\x00\x01binary\xff\n'
# ---------------- movingai-map (plan)
M='movingai-map'
e(M,'type-hex.map',"type hex\nheight 2\nwidth 2\nmap\n..\n..\n",'line 1, column 6')
e(M,'no-type-line.map',"height 2\nwidth 2\nmap\n..\n..\n",'type octile')
e(M,'unknown-character.map',"type octile\nheight 2\nwidth 3\nmap\n...\n.#.\n",'line 6, column 2')
e(M,'header-65535x65535.map',"type octile\nheight 65535\nwidth 65535\nmap\n",'line 3')
e(M,'header-overflow.map',"type octile\nheight 18446744073709551615\nwidth 18446744073709551615\nmap\n",'line 3')
e(M,'ragged-row.map',"type octile\nheight 2\nwidth 3\nmap\n...\n..\n",'line 6')
e(M,'too-many-rows.map',"type octile\nheight 1\nwidth 2\nmap\n..\n..\n",'line 6')
e(M,'too-few-rows.map',"type octile\nheight 3\nwidth 2\nmap\n..\n",'height is 3')
e(M,'height-not-a-count.map',"type octile\nheight x\nwidth 2\nmap\n..\n",'line 2, column 8')
e(M,'negative-width.map',"type octile\nheight 1\nwidth -2\nmap\n..\n",'line 3')
e(M,'zero-width.map',"type octile\nheight 1\nwidth 0\nmap\n\n",'empty')
e(M,'no-map-line.map',"type octile\nheight 1\nwidth 1\n",'no `map` line')
e(M,'empty.map',"",'no `map` line')
e(M,'garbage-header.map',"hello world\n",'line 1')
e(M,'binary.map',BIN,'not UTF-8')
e(M,'tab-in-row.map',"type octile\nheight 1\nwidth 3\nmap\n.\t.\n",'line 5, column 2')
# ---------------- movingai-scen (library read_scen)
S='movingai-scen'
e(S,'eight-fields.scen',"version 1\n0\tm.map\t3\t3\t0\t0\t1\t1\n",'line 2')
e(S,'bad-count.scen',"version 1\n0\tm.map\t3\t3\t0\t0\t1\tx\t1.0\n",'line 2, column 8')
e(S,'nan-length.scen',"version 1\n0\tm.map\t3\t3\t0\t0\t1\t1\tnan\n",'line 2, column 9')
e(S,'negative-length.scen',"version 1\n0\tm.map\t3\t3\t0\t0\t1\t1\t-1\n",'line 2, column 9')
e(S,'bucket-overflow.scen',"version 1\n4294967296\tm.map\t3\t3\t0\t0\t1\t1\t1.0\n",'line 2, column 1')
e(S,'huge-count.scen',"version 1\n0\tm.map\t3\t3\t0\t0\t1\t99999999999999999999999\t1.0\n",'line 2, column 8')
e(S,'binary.scen',BIN,'not UTF-8')
# ---------------- grid-scenario (plan)
G='grid-scenario'
base='''[map]
rows = [".....", ".@@@.", "....."]
connectivity = 8

[robot]
start = [0, 0]
goal = [4, 2]
radius = 0.0

[time]
horizon = 30

[conformal]
scores = [[0.1], [0.2], [0.3], [0.4], [0.5], [0.6], [0.7], [0.8], [0.9]]
confidence_levels = [0.9, 0.8]
min_confidence = 0.8
gamma = 0.0
goal_mode = "arrive"

[[obstacles]]
radius = 0.5
path = [[2.0, 0.0], [2.5, 0.0], [3.0, 0.0]]
'''
def sc(name, old, new, sub, more=None):
    assert old in base, old
    e(G,name,base.replace(old,new,1),sub,more=more)
w('good','scenario.toml',base)
e(G,'not-toml.toml',"this is not toml\n",'line 1')
sc('missing-robot.toml','[robot]\nstart = [0, 0]\ngoal = [4, 2]\nradius = 0.0\n','','robot')
sc('unknown-key.toml','radius = 0.0\n','radius = 0.0\nspeed = 2\n','line 9')
sc('start-three-coordinates.toml','start = [0, 0]','start = [0, 0, 7]','line 6')
sc('path-point-three-coordinates.toml','[3.0, 0.0]]','[3.0, 0.0, 1.0]]','line 22')
sc('scores-5.toml','scores = [[0.1], [0.2], [0.3], [0.4], [0.5], [0.6], [0.7], [0.8], [0.9]]','scores = 5','line 14')
sc('start-outside.toml','start = [0, 0]','start = [9, 0]','robot.start')
sc('start-blocked.toml','start = [0, 0]','start = [1, 1]','robot.start')
sc('start-collides.toml','start = [0, 0]','start = [2, 0]','robot.start')
sc('goal-negative.toml','goal = [4, 2]','goal = [-4, 2]','robot.goal')
sc('goal-float.toml','goal = [4, 2]','goal = [4.5, 2]','line 7')
sc('horizon-negative.toml','horizon = 30','horizon = -1','time.horizon')
sc('horizon-over-cap.toml','horizon = 30','horizon = 20000000','time.horizon')
sc('horizon-i64-overflow.toml','horizon = 30','horizon = 9223372036854775808','line 11')
sc('connectivity-6.toml','connectivity = 8','connectivity = 6','map.connectivity')
sc('map-file-and-rows.toml','connectivity = 8','connectivity = 8\nfile = "x.map"','map')
sc('map-file-missing.toml','rows = [".....", ".@@@.", "....."]','file = "no-such-map.map"','map.file')
sc('rows-ragged.toml','".@@@."','".@@."','map.rows')
sc('rows-unknown-character.toml','".@@@."','".@#@."','map.rows')
sc('rows-empty.toml','rows = [".....", ".@@@.", "....."]','rows = []','map.rows')
sc('scores-negative.toml','[0.5]','[-0.5]','conformal.scores')
sc('scores-nan.toml','[0.5]','[nan]','conformal.scores')
sc('scores-ragged.toml','[0.5]','[0.5, 0.6]','conformal.scores')
sc('scores-empty.toml','scores = [[0.1], [0.2], [0.3], [0.4], [0.5], [0.6], [0.7], [0.8], [0.9]]','scores = []','conformal.scores')
sc('scores-file-missing.toml','scores = [[0.1], [0.2], [0.3], [0.4], [0.5], [0.6], [0.7], [0.8], [0.9]]','scores = "no-such-scores.csv"','conformal.scores')
sc('levels-over-1.toml','confidence_levels = [0.9, 0.8]','confidence_levels = [1.5]','conformal.confidence_levels')
sc('levels-empty.toml','confidence_levels = [0.9, 0.8]','confidence_levels = []','conformal.confidence_levels')
sc('levels-251.toml','confidence_levels = [0.9, 0.8]','confidence_levels = ['+', '.join(str(round(0.99-0.003*i,4)) for i in range(251))+']','conformal.confidence_levels')
sc('min-confidence-text.toml','min_confidence = 0.8','min_confidence = "high"','conformal.min_confidence')
sc('min-confidence-2.toml','min_confidence = 0.8','min_confidence = 2','conformal.min_confidence')
sc('min-confidence-array.toml','min_confidence = 0.8','min_confidence = [0.8]','line 16')
sc('gamma-2.toml','gamma = 0.0','gamma = 2.0','conformal.gamma')
sc('goal-mode-fly.toml','goal_mode = "arrive"','goal_mode = "fly"','line 18')
sc('obstacle-radius-negative.toml','radius = 0.5','radius = -0.5','obstacles[0].radius')
sc('obstacle-radius-text.toml','radius = 0.5','radius = "big"','line 21')
sc('obstacle-path-empty.toml','path = [[2.0, 0.0], [2.5, 0.0], [3.0, 0.0]]','path = []','obstacles[0].path')
sc('obstacle-path-inf.toml','[2.5, 0.0]','[inf, 0.0]','obstacles[0].path[1]')
sc('robot-radius-nan.toml','radius = 0.0','radius = nan','robot.radius')
sc('duplicate-key.toml','horizon = 30','horizon = 30\nhorizon = 40','line 12')
e(G,'binary.toml',BIN,'not UTF-8')
e(G,'empty.toml','','missing field')
# ---------------- scores-csv (quantiles, coverage x2, plan, gate)
C='scores-csv'
w('good','scores.csv',"h1\n"+"".join(f"{0.1*j:.1f}\n" for j in range(1,10)))
e(C,'not-a-number.csv',"h1,h2\n0.1,0.2\n0.3,abc\n",'line 3, column 2')
e(C,'nan.csv',"h1\n0.1\nNaN\n",'line 3, column 1')
e(C,'infinity.csv',"h1\n0.1\ninf\n",'line 3, column 1')
e(C,'exponent-overflow.csv',"h1\n0.1\n1e400\n",'line 3, column 1')
e(C,'negative.csv',"h1\n0.1\n-0.2\n",'line 3, column 1')
e(C,'ragged.csv',"h1,h2\n0.1,0.2\n0.3\n",'line 3')
e(C,'header-only.csv',"h1\n",'line 1')
e(C,'empty.csv',"",'line 1')
e(C,'comments-only.csv',"# nothing\n# here\n",'header')
e(C,'hex.csv',"h1\n0x10\n",'line 2, column 1')
e(C,'binary.csv',BIN,'line')
# ---------------- stream-csv (acp)
A='stream-csv'
e(A,'header-only.csv',"score,base\n",'line 1')
e(A,'negative-score.csv',"score,base\n1,1\n-1,1\n",'line 3, column 1')
e(A,'negative-base.csv',"score,base\n1,1\n1,-2\n",'line 3, column 2')
e(A,'missing-base.csv',"score\n1\n",'line 1')
e(A,'nan.csv',"score,base\n1,NaN\n",'line 2, column 2')
e(A,'not-a-number.csv',"score,base\n1,x\n",'line 2, column 2')
e(A,'ragged.csv',"score,base\n1,1\n2\n",'line 3')
e(A,'empty.csv',"",'line 1')
e(A,'binary.csv',BIN,'line')
# ---------------- tracks (calibrate, online, predict-eval)
T='tracks'
good_tracks="".join(f"{10*k} {p} {0.4*k+p:.2f} {0.1*p*k:.2f}\n" for k in range(60) for p in (1,2,3))
w('good','tracks.txt',good_tracks)
e(T,'three-columns.txt',"10 1 0.0 0.0\n20 1 0.5\n",'line 2')
e(T,'five-columns.txt',"10 1 0.0 0.0\n20 1 0.5 0.0 7\n",'line 2')
e(T,'nan.txt',"10 1 0.0 0.0\n20 1 NaN 0.0\n",'line 2')
e(T,'infinity.txt',"10 1 0.0 0.0\n20 1 inf 0.0\n",'line 2')
e(T,'not-a-number.txt',"10 1 0.0 0.0\n20 1 abc 0.0\n",'line 2')
e(T,'fractional-frame.txt',"10 1 0.0 0.0\n20.5 1 0.5 0.0\n",'line 2')
e(T,'huge-id.txt',"10 1 0.0 0.0\n1e20 1 0.5 0.0\n",'line 2')
e(T,'duplicate.txt',"10 1 0.0 0.0\n10 1.0 0.5 0.0\n",'line 2')
e(T,'binary.txt',BIN,'line 1')
e(T,'empty.txt',"",'no ',more={'predict-eval':'no pedestrian'})
e(T,'comments-only.txt',"# a\n\n# b\n",'no ',more={'predict-eval':'no pedestrian'})
# ---------------- predictions-csv (calibrate, online; good tracks)
P='predictions-csv'
e(P,'missing-column.csv',"frame,ped,x,y\n10,1,0,0\n",'line 1')
e(P,'horizon-0.csv',"frame,ped,horizon,x,y\n10,1,0,0,0\n",'line 2')
e(P,'horizon-fraction.csv',"frame,ped,horizon,x,y\n10,1,1.5,0,0\n",'line 2')
e(P,'horizon-huge.csv',"frame,ped,horizon,x,y\n10,1,100000,0,0\n",'line 2')
e(P,'duplicate.csv',"frame,ped,horizon,x,y\n10,1,1,0,0\n10,1,1,1,1\n",'line 3')
e(P,'nan.csv',"frame,ped,horizon,x,y\n10,1,1,NaN,0\n",'line 2')
e(P,'not-a-number.csv',"frame,ped,horizon,x,y\n10,1,1,zero,0\n",'line 2')
e(P,'ragged.csv',"frame,ped,horizon,x,y\n10,1,1,0\n",'line 2')
e(P,'empty.csv',"",'line 1')
e(P,'binary.csv',BIN,'line')
e(P,'no-match.csv',"frame,ped,horizon,x,y\n999990,77,1,0,0\n",'no frame')
# ---------------- trajnet-ndjson (library TrajNet::read)
N='trajnet-ndjson'
good='{"track": {"f": 0, "p": 1, "x": 0.0, "y": 1.0}}\n'
e(N,'not-json.ndjson',good+"not json\n",'line 2')
e(N,'missing-field.ndjson',good+'{"track": {"f": 1}}\n','line 2')
e(N,'neither.ndjson',good+'\n{"other": 1}\n','line 3')
e(N,'fractional-frame.ndjson',good+'{"track": {"f": 0.5, "p": 1, "x": 0, "y": 0}}\n','line 2')
e(N,'string-coordinate.ndjson',good+'{"track": {"f": 1, "p": 1, "x": "a", "y": 0}}\n','line 2')
e(N,'duplicate.ndjson',good+'{"scene": {"id": 0, "p": 1, "s": 0, "e": 1}}\n'+good,'line 3')
e(N,'scene-missing-end.ndjson','{"scene": {"id": 0, "p": 1, "s": 0}}\n','line 1')
e(N,'nan-literal.ndjson','{"track": {"f": 0, "p": 1, "x": NaN, "y": 0}}\n','line 1')
e(N,'number-overflow.ndjson','{"track": {"f": 0, "p": 1, "x": 1e400, "y": 0}}\n','line 1')
e(N,'binary.ndjson',BIN,'line 1')
# ---------------- urdf (rrt)
U='urdf'
box='<collision><geometry><box size="0.6 0.4 0.1"/></geometry></collision>'
e(U,'html.urdf',"<!DOCTYPE html>\n<html><head><title>robot</title></head><body><p>moved</p></body></html>\n",'not a URDF')
e(U,'duplicate-link-names.urdf',f'<robot name="r"><link name="base">{box}</link><link name="base">{box}</link></robot>\n','appears twice')
e(U,'no-links.urdf','<robot name="r"></robot>\n','no <link>')
e(U,'mesh.urdf','<robot name="r"><link name="base"><collision><geometry><mesh filename="base.stl"/></geometry></collision></link></robot>\n','mesh')
e(U,'missing-child-link.urdf',f'<robot name="r"><link name="base">{box}</link><joint name="j" type="fixed"><parent link="base"/><child link="arm"/></joint></robot>\n','not defined')
e(U,'fixed-cycle.urdf',f'<robot name="r"><link name="a">{box}</link><link name="b">{box}</link><joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint><joint name="j2" type="fixed"><parent link="b"/><child link="a"/></joint></robot>\n','root link')
e(U,'negative-size.urdf','<robot name="r"><link name="base"><collision><geometry><box size="-1 1 1"/></geometry></collision></link></robot>\n','sizes must be finite')
e(U,'nan-size.urdf','<robot name="r"><link name="base"><collision><geometry><cylinder radius="nan" length="1"/></geometry></collision></link></robot>\n','sizes must be finite')
e(U,'no-collision.urdf','<robot name="r"><link name="base"/></robot>\n','no collision geometry')
e(U,'flat.urdf','<robot name="r"><link name="base"><collision><geometry><box size="0 0 1"/></geometry></collision></link></robot>\n','no area')
e(U,'not-xml.urdf','hello, robot\n','no XML element')
e(U,'unclosed.urdf','<robot name="r"><link name="base">\n','unclosed.urdf')
e(U,'binary.urdf',BIN,'not UTF-8')
# ---------------- safetensors (calibrate, online, predict-eval: --predictor lstm:FILE)
F='safetensors'
def st(tensors, meta):
    header={}; data=b''
    if meta is not None: header['__metadata__']=meta
    for name,(shape,values) in tensors.items():
        b=b''.join(struct.pack('<f',v) for v in values)
        header[name]={'dtype':'F32','shape':shape,'data_offsets':[len(data),len(data)+len(b)]}
        data+=b
    h=json.dumps(header).encode()
    h+=b' '*((8-len(h)%8)%8)
    return struct.pack('<Q',len(h))+h+data
E,H=1,1
def tensors(head_w=0.1, skip=None, extra=False, shape_bad=False, nan=False):
    t={}
    for name,shape in [("encoder_embed.weight",[2,E]),("encoder_embed.bias",[E]),("encoder.input.weight",[E,4*H]),("encoder.input.bias",[4*H]),("encoder.recurrent.weight",[H,4*H]),("decoder_embed.weight",[2,E]),("decoder_embed.bias",[E]),("decoder.input.weight",[E,4*H]),("decoder.input.bias",[4*H]),("decoder.recurrent.weight",[H,4*H]),("head.weight",[H,2]),("head.bias",[2])]:
        if name==skip: continue
        n=1
        for d in shape: n*=d
        v=[0.1]*n
        if name=='head.weight': v=[head_w]*n
        if name=='head.bias' and nan: v=[float('nan')]*n
        if name=='head.bias' and shape_bad: shape=[3]; v=[0.1]*3
        t[name]=(shape,v)
    if extra: t['extra.weight']=([1],[0.0])
    return t
meta={'cpnav.hidden':str(H),'cpnav.embed':str(E)}
w('good','model.safetensors',st(tensors(),meta))
e(F,'text.safetensors',"this is not a model\n",'not a safetensors file')
e(F,'empty.safetensors',b'','not a safetensors file')
e(F,'header-length-u64-max.safetensors',struct.pack('<Q',2**64-1)+b'{}','not a safetensors file')
e(F,'truncated.safetensors',st(tensors(),meta)[:60],'not a safetensors file')
e(F,'no-metadata.safetensors',st(tensors(),None),'metadata cpnav.hidden')
e(F,'hidden-0.safetensors',st(tensors(),{'cpnav.hidden':'0','cpnav.embed':'1'}),'metadata cpnav.hidden')
e(F,'missing-tensor.safetensors',st(tensors(skip='head.bias'),meta),'head.bias is missing')
e(F,'extra-tensor.safetensors',st(tensors(extra=True),meta),'unexpected tensor')
e(F,'wrong-shape.safetensors',st(tensors(shape_bad=True),meta),'head.bias')
e(F,'nan-weight.safetensors',st(tensors(nan=True),meta),'non-finite weight')
e(F,'huge-weights.safetensors',st(tensors(head_w=3e38),meta),'not finite')
for fmt,rows in expect.items():
    with open(os.path.join(R,fmt,'EXPECT'),'w') as f:
        f.write("# file  command  what the one-line message must contain besides the file name\n# (command * = every command that reads this format; a named command overrides *)\n")
        for name,cmd,sub in rows:
            f.write(f"{name}\t{cmd}\t{sub}\n")
print({k:len(v) for k,v in expect.items()})
