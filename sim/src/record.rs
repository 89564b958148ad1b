//! `--record`: a frame-by-frame scene log as one self-contained HTML page
//! that replays it (a top view and a front view drawn on canvases, with a
//! frame slider). No network and no libraries: the page embeds the log.

use crate::env::RecordedFrame;
use crate::scene::SceneSpec;
use serde::Serialize;

#[derive(Serialize)]
struct BodyShapes<'a> {
    name: &'a str,
    color: [f32; 3],
    /// `[hx, hy, hz, ox, oy, oz]` per cuboid.
    boxes: Vec<[f32; 6]>,
}

#[derive(Serialize)]
struct Log<'a> {
    title: &'a str,
    bodies: Vec<BodyShapes<'a>>,
    frames: &'a [RecordedFrame],
    /// `(frame, label)` where each behavior starts.
    marks: &'a [(u64, String)],
}

/// The replay page for `frames` of `scene`.
pub fn html(scene: &SceneSpec, frames: &[RecordedFrame], marks: &[(u64, String)], title: &str) -> String {
    let bodies = scene
        .bodies
        .iter()
        .map(|b| BodyShapes {
            name: &b.name,
            color: b.color,
            boxes: b.shapes.iter().map(|s| [s.cuboid[0], s.cuboid[1], s.cuboid[2], s.offset[0], s.offset[1], s.offset[2]]).collect(),
        })
        .collect();
    let log = Log { title, bodies, frames, marks };
    // `</` cannot appear inside the script element.
    let data = serde_json::to_string(&log).unwrap_or_else(|_| "{}".into()).replace("</", "<\\/");
    PAGE.replace("__TITLE__", &title.replace('<', "&lt;")).replace("__DATA__", &data)
}

const PAGE: &str = r#"<!doctype html>
<html><head><meta charset="utf-8"><title>__TITLE__</title>
<style>body{font-family:sans-serif;margin:16px}canvas{border:1px solid #ccc;margin-right:8px}#info{margin:8px 0}</style>
</head><body>
<h3>__TITLE__</h3>
<div><canvas id="top" width="480" height="360"></canvas><canvas id="front" width="480" height="360"></canvas></div>
<div id="info"></div>
<input id="slider" type="range" min="0" value="0" style="width:968px"> <button id="play">play</button>
<script>
const LOG = __DATA__;
const top_ = document.getElementById('top').getContext('2d');
const front = document.getElementById('front').getContext('2d');
const slider = document.getElementById('slider');
slider.max = LOG.frames.length - 1;
const S = 600;
function rgb(c){return `rgb(${c.map(v=>Math.round(v*255)).join(',')})`;}
function draw(ctx, f, view){
  ctx.clearRect(0,0,480,360);
  ctx.fillStyle='#333';ctx.fillText(view==='top'?'top view (x right, y up)':'front view (x right, z up)',8,14);
  const items=[];
  LOG.bodies.forEach((b,i)=>{const p=f.bodies[i];b.boxes.forEach(bx=>items.push({b,p,bx}));});
  items.sort((a,b)=>view==='top'?(a.p[2]+a.bx[5])-(b.p[2]+b.bx[5]):(b.p[1]+b.bx[4])-(a.p[1]+a.bx[4]));
  for(const {b,p,bx} of items){
    const c=Math.cos(p[3]),s=Math.sin(p[3]);
    const ox=p[0]+c*bx[3]-s*bx[4], oy=p[1]+s*bx[3]+c*bx[4], oz=p[2]+bx[5];
    ctx.save();
    if(view==='top'){ctx.translate(240+ox*S,200-oy*S);ctx.rotate(-p[3]);ctx.fillStyle=rgb(b.color);ctx.fillRect(-bx[0]*S,-bx[1]*S,2*bx[0]*S,2*bx[1]*S);ctx.strokeRect(-bx[0]*S,-bx[1]*S,2*bx[0]*S,2*bx[1]*S);}
    else{const hx=Math.abs(c*bx[0])+Math.abs(s*bx[1]);ctx.translate(240+ox*S,250-oz*S);ctx.fillStyle=rgb(b.color);ctx.fillRect(-hx*S,-bx[2]*S,2*hx*S,2*bx[2]*S);ctx.strokeRect(-hx*S,-bx[2]*S,2*hx*S,2*bx[2]*S);}
    ctx.restore();
  }
  const g=f.gripper, w=Math.max(g[4],0.004)*S/2;
  ctx.fillStyle='black';
  if(view==='top'){ctx.fillRect(240+g[0]*S-w-3,200-g[1]*S-4,3,8);ctx.fillRect(240+g[0]*S+w,200-g[1]*S-4,3,8);}
  else{ctx.fillRect(240+g[0]*S-w-3,250-g[2]*S-12,3,24);ctx.fillRect(240+g[0]*S+w,250-g[2]*S-12,3,24);}
}
function show(k){
  const f=LOG.frames[k];draw(top_,f,'top');draw(front,f,'front');
  let label='';for(const [fr,l] of LOG.marks){if(fr<=f.frame)label=l;}
  document.getElementById('info').textContent=`frame ${f.frame}  ${label}`;
}
slider.oninput=()=>show(+slider.value);
let timer=null;
document.getElementById('play').onclick=()=>{if(timer){clearInterval(timer);timer=null;return;}
  timer=setInterval(()=>{let k=(+slider.value+1)%LOG.frames.length;slider.value=k;show(k);},33);};
show(0);
</script></body></html>
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn page_embeds_the_log_safely() {
        let spec = SceneSpec::parse("name = \"s\"\ncamera = { position = [0, 0, 1] }\n[predicates]\n[[body]]\nname = \"a</script>\"\nkind = \"fixed\"\nposition = [0, 0, 0]\nshapes = [{ cuboid = [1, 1, 1] }]\n", std::path::Path::new("s")).expect("parses");
        let frames = vec![RecordedFrame { frame: 0, gripper: [0.0; 5], bodies: vec![[0.0; 4]] }];
        let page = html(&spec, &frames, &[(0, "(go)".into())], "t");
        assert_eq!(page.matches("</script>").count(), 1, "the body name must not close the script");
        assert!(page.contains("\"frames\":[{\"frame\":0"));
    }
}
