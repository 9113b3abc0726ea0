"""2D->3D lifting, NAO kinematics and retargeting, the simulated NAO and its videos,
speak-while-gesturing playback (the paper's Algorithm 1) and NAOqi export."""
