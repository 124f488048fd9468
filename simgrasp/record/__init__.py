"""Recordings: every trial and every analytic verdict as MCAP (Foxglove) and .rrd (rerun), and replay.

- samples: TrialSamples (the one per-sample source both sinks read), Part/scene geometry, outcome tables
- sink: the Sink interface and the formats (mcap, rrd, npz), imported only when asked for
- mcap_sink: foxglove.SceneUpdate / FrameTransforms / JSON figures, chunked, compressed and indexed
- rerun_sink: Mesh3D, Transform3D on `sim_time`, Arrows3D, Points3D, Scalars, TextLog and a blueprint
- verdict: the analytic verdict of a pair as one static scene; `pairs --record`
- trials: SimRecorder, the `sim --record` hook (per-trial files, index.json, outcomes.mcap)
- index: DIR/index.json
- replay: `simgrasp replay`

May import: every stage up to simgrasp.store (sim included). rerun and mcap are imported lazily.
"""
