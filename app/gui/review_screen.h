#pragma once
/// \file review_screen.h
/// The review screen: the recorded sessions of the trainee database (filtered by trainee,
/// scenario and date), and the replay of one: the 3D view at the playhead, a timeline slider,
/// play/pause at 0.25x..4x, the force plot with the band, the limit and the events (a click seeks),
/// the event list (a click seeks), and export of the replay as video (MJPG .avi / mp4v .mp4) or of
/// the frame at the playhead as PNG (video_export.h). The replay is the session re-simulated in
/// virtual time on a worker thread (replay_model.h); the screen is Busy while that loads and
/// while a video is written (a few frames per UI frame: rendering needs the UI's GL context).
/// When the trainee screen sets ctx.requested_session, Enter() opens that session.
///
/// UI-script actions (Act), as /work/actions.md agrees; bad arguments are errors naming the action,
/// the argument and the rule:
///   filter {trainee?, scenario?, since?: "YYYY-MM-DD", until?: "YYYY-MM-DD"}
///       lists the sessions matching all given (omitted: any); since and until are UTC days, both
///       inclusive. Replaces the whole filter.
///   open {session: id | "latest"}
///       loads that session (an id of the database, or the newest listed one) for playback;
///       Busy while loading; a running video export must end first.
///   seek {time_s}                time_s >= 0 (s), past the end shows the last tick; pauses nothing.
///   play {speed?}                speed in [0.25, 4] (default: the current, 1 at first); at the end
///                                restarts from 0.
///   pause {}
///   export_video {path, fps?: 30, format?: "avi"|"mp4" (default from the extension), width?: 960,
///                 height?: 540, speed?: 1}       Busy while writing; the path appears only when done.
///   export_png {path, width?: 960, height?: 540} the frame at the playhead, written at once.
///
/// Annotate keys: sessions (count listed), session_id (the open replay, 0: none), time_s,
/// duration_s, playing, speed, view_rect [x,y,w,h] (ImGui px of the 3D image), rod_nodes_px
/// [[x,y],...] (the playhead's rod nodes projected, framebuffer px; empty while the view cannot
/// project), plot_rect [x,y,w,h] (the force plot's frame, ImGui px), plot_area (its data area),
/// plot_points (vertices of the force line drawn), band_n [lo, hi], limit_n, events (count),
/// exported (path of the last finished export, "" none), loading (bool), load_error,
/// export_progress (0..1, while writing), export_error, ticks (of the open replay),
/// bytes_per_s (memory of the replay per second of session).
#include <memory>

#include "screen.h"
