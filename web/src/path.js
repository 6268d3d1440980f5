// The drawn path as a PathConstraint (the README's path file, as proto fields): points on the floor and a
// behaviour per stretch, from the stretch's label (merged where consecutive stretches share one), over
// horizontal arc length in metres. The page and its test both use this, so the C++ client can be asked
// for exactly the same request.
export function pathConstraint(path, labels) {
  const points = path.map(([x, z]) => ({ x, y: 0, z }));
  const behaviours = [];
  let s = 0;
  for (let i = 1; i < path.length; ++i) {
    const len = Math.hypot(path[i][0] - path[i - 1][0], path[i][1] - path[i - 1][1]);
    const label = labels[i];
    if (label) {
      const last = behaviours[behaviours.length - 1];
      if (last && last.label === label && last.toM === s) last.toM = s + len;
      else behaviours.push({ label, fromM: s, toM: s + len });
    }
    s += len;
  }
  return { points, behaviours };
}

/// The same constraint in the README's JSON form (essgraph-client synth --path FILE).
export function pathFileJson(c) {
  return JSON.stringify({
    points: c.points.map((p) => [p.x, p.y, p.z]),
    behaviours: c.behaviours.map((b) => ({ label: b.label, from_m: b.fromM, to_m: b.toM })),
  });
}
