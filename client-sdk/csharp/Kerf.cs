// Kerf's client SDK for C# (Unity, HoloLens, Mono/.NET): P/Invoke over the
// C ABI (client-sdk/kerf_client.h). The same shape a Unity script uses:
//
//   using (var client = new Kerf.Client(domainId: -1)) {
//     client.WaitForServer(5.0);
//     client.Relocalize("drill", "auto");          // throws Kerf.RequestException
//     if (client.TryPredict("drill", Kerf.Client.Now() + 0.016, out Kerf.Pose p)) { ... }
//     Kerf.Mesh mesh = client.GetMesh("beam-7");    // vertices, triangles
//   }
//
// Threading: OnPose/OnMesh handlers run on a DDS thread (as in the C ABI):
// copy the data and return; in Unity, hand it to the main thread (e.g. a
// ConcurrentQueue read in Update()). The delegates are kept alive by the
// Client until RemoveCallback or Dispose.
using System;
using System.Collections.Generic;
using System.Runtime.InteropServices;
using System.Text;

namespace Kerf {

[StructLayout(LayoutKind.Sequential, CharSet = CharSet.Ansi)]
public struct Pose {
  [MarshalAs(UnmanagedType.ByValTStr, SizeConst = 64)] public string ToolId;
  [MarshalAs(UnmanagedType.ByValTStr, SizeConst = 64)] public string BeamId;
  public uint MapVersion;
  public ulong FrameSeq;
  public double ExposureTime;  // Unix s, mid-exposure
  public double PublishTime;
  public double ReceiveTime;
  [MarshalAs(UnmanagedType.ByValArray, SizeConst = 3)] public double[] Position;     // metres
  [MarshalAs(UnmanagedType.ByValArray, SizeConst = 4)] public double[] Orientation;  // x y z w
  [MarshalAs(UnmanagedType.ByValArray, SizeConst = 36)] public double[] Covariance;  // 6x6 row-major
  public uint MarkersUsed;
  public float ReprojectionRmsPx;
  public int State;  // 0 idle, 1 ok, 2 lost, 3 relocalizing, 4 mapping
  public bool Ok { get { return State == 1; } }
}

[StructLayout(LayoutKind.Sequential, CharSet = CharSet.Ansi)]
public struct BeamInfo {
  [MarshalAs(UnmanagedType.ByValTStr, SizeConst = 64)] public string BeamId;
  public uint MapVersion;
  public uint NumMarkers;
  public uint NumVertices;
  public uint NumTriangles;
  public double TagSize;
  [MarshalAs(UnmanagedType.ByValTStr, SizeConst = 32)] public string Family;
  public double Updated;
}

[StructLayout(LayoutKind.Sequential, CharSet = CharSet.Ansi)]
public struct ToolStatus {
  [MarshalAs(UnmanagedType.ByValTStr, SizeConst = 64)] public string ToolId;
  [MarshalAs(UnmanagedType.ByValTStr, SizeConst = 128)] public string Camera;
  public int CameraState;
  [MarshalAs(UnmanagedType.ByValTStr, SizeConst = 256)] public string CameraMessage;
  public int State;
  [MarshalAs(UnmanagedType.ByValTStr, SizeConst = 64)] public string BeamId;
  public uint MapVersion;
  public double Fps;
  public double LatencyP50Ms;
  public double LatencyP99Ms;
  public ulong FramesCaptured;
  public ulong FramesPublished;
  public ulong FramesDropped;
  public uint CameraReopens;
}

[StructLayout(LayoutKind.Sequential, CharSet = CharSet.Ansi)]
public struct ServerStatus {
  [MarshalAs(UnmanagedType.ByValTStr, SizeConst = 64)] public string ServerId;
  [MarshalAs(UnmanagedType.ByValTStr, SizeConst = 32)] public string Version;
  public double Stamp;
  public uint NumBeams;
  public int MappingBusy;
  public uint NumTools;
}

public sealed class Mesh {
  public string BeamId;
  public uint MapVersion;
  public float[] Vertices;   // x, y, z per vertex, metres, beam frame
  public uint[] Triangles;   // 3 indices per triangle, CCW from outside
  public int VertexCount { get { return Vertices.Length / 3; } }
  public int TriangleCount { get { return Triangles.Length / 3; } }
}

// A request kerfd refused or did not answer; Field names the request field.
public sealed class RequestException : Exception {
  public readonly int Code;
  public readonly string Field;
  public RequestException(string request, int code, string field, string message)
      : base(request + ": " + field + ": " + CodeName(code) + ": " + message) {
    Code = code;
    Field = field;
  }
  public static string CodeName(int code) {
    switch (code) {
      case 0: return "ok";
      case 1: return "malformed";
      case 2: return "unknown_tool";
      case 3: return "unknown_beam";
      case 4: return "busy";
      case 5: return "failed";
      case 6: return "not_available";
      case -1: return "timeout";
      case -2: return "no_server";
      case -3: return "bad_argument";
      default: return "code " + code;
    }
  }
}

internal static class Native {
  const string Lib = "kerf_client";  // libkerf_client.so (LD_LIBRARY_PATH or the system)

  [UnmanagedFunctionPointer(CallingConvention.Cdecl)]
  public delegate void PoseCallback(IntPtr pose, IntPtr user);
  [UnmanagedFunctionPointer(CallingConvention.Cdecl)]
  public delegate void MeshCallback(IntPtr beamId, uint mapVersion, IntPtr vertices,
                                    UIntPtr numVertices, IntPtr triangles,
                                    UIntPtr numTriangles, IntPtr user);

  [DllImport(Lib)] public static extern IntPtr kerf_client_create(int domainId, StringBuilder err, UIntPtr errLen);
  [DllImport(Lib)] public static extern void kerf_client_destroy(IntPtr client);
  [DllImport(Lib)] public static extern int kerf_client_wait_for_server(IntPtr client, double timeoutS);
  [DllImport(Lib)] public static extern int kerf_client_server_alive(IntPtr client);
  [DllImport(Lib)] public static extern int kerf_client_latest_pose(IntPtr client, string toolId, out Pose pose);
  [DllImport(Lib)] public static extern int kerf_client_predict(IntPtr client, string toolId, double unixTime, out Pose pose);
  [DllImport(Lib)] public static extern int kerf_client_on_pose(IntPtr client, string toolId, PoseCallback cb, IntPtr user);
  [DllImport(Lib)] public static extern int kerf_client_on_mesh(IntPtr client, MeshCallback cb, IntPtr user);
  [DllImport(Lib)] public static extern void kerf_client_remove_callback(IntPtr client, int id);
  [DllImport(Lib)] public static extern int kerf_client_relocalize(IntPtr client, string toolId, string beamId, double timeoutS, StringBuilder message, UIntPtr messageLen);
  [DllImport(Lib)] public static extern int kerf_client_start_mapping(IntPtr client, string toolId, string beamId, double timeoutS, StringBuilder message, UIntPtr messageLen);
  [DllImport(Lib)] public static extern int kerf_client_finish_mapping(IntPtr client, string toolId, double timeoutS, StringBuilder message, UIntPtr messageLen);
  [DllImport(Lib)] public static extern int kerf_client_get_mesh(IntPtr client, string beamId, double timeoutS, StringBuilder message, UIntPtr messageLen);
  [DllImport(Lib)] public static extern int kerf_client_list_beams(IntPtr client, double timeoutS, [Out] BeamInfo[] beams, UIntPtr capacity, out UIntPtr count);
  [DllImport(Lib)] public static extern UIntPtr kerf_client_beams(IntPtr client, [Out] BeamInfo[] beams, UIntPtr capacity);
  [DllImport(Lib)] public static extern UIntPtr kerf_client_tools(IntPtr client, byte[] ids, UIntPtr capacity);
  [DllImport(Lib)] public static extern UIntPtr kerf_client_mesh_ids(IntPtr client, byte[] ids, UIntPtr capacity);
  [DllImport(Lib)] public static extern int kerf_client_status(IntPtr client, out ServerStatus status, [Out] ToolStatus[] tools, UIntPtr capacity);
  [DllImport(Lib)] public static extern int kerf_client_mesh(IntPtr client, string beamId, out IntPtr vertices, out UIntPtr numVertices, out IntPtr triangles, out UIntPtr numTriangles, out uint mapVersion);
  [DllImport(Lib)] public static extern void kerf_client_free(IntPtr p);
  [DllImport(Lib)] public static extern double kerf_now();
  [DllImport(Lib)] public static extern IntPtr kerf_client_version();
  [DllImport(Lib)] public static extern int kerf_client_protocol_version();
}

public sealed class Client : IDisposable {
  IntPtr handle_;
  // Delegates passed to native code must outlive their registration.
  readonly Dictionary<int, Delegate> callbacks_ = new Dictionary<int, Delegate>();

  public Client(int domainId = -1) {
    var err = new StringBuilder(256);
    handle_ = Native.kerf_client_create(domainId, err, (UIntPtr)err.Capacity);
    if (handle_ == IntPtr.Zero) throw new InvalidOperationException("kerf: cannot join the DDS domain: " + err);
  }

  public static double Now() { return Native.kerf_now(); }
  public static string Version { get { return Marshal.PtrToStringAnsi(Native.kerf_client_version()); } }
  public static int ProtocolVersion { get { return Native.kerf_client_protocol_version(); } }

  IntPtr H { get { if (handle_ == IntPtr.Zero) throw new ObjectDisposedException("Kerf.Client"); return handle_; } }

  public bool WaitForServer(double timeoutS) { return Native.kerf_client_wait_for_server(H, timeoutS) == 1; }
  public bool ServerAlive { get { return Native.kerf_client_server_alive(H) == 1; } }

  public bool TryGetLatest(string tool, out Pose pose) { return Native.kerf_client_latest_pose(H, tool, out pose) == 1; }
  public bool TryPredict(string tool, double unixTime, out Pose pose) { return Native.kerf_client_predict(H, tool, unixTime, out pose) == 1; }

  // Every pose of `tool` ("" = all); runs on a DDS thread.
  public int OnPose(string tool, Action<Pose> handler) {
    Native.PoseCallback cb = (ptr, user) => handler((Pose)Marshal.PtrToStructure(ptr, typeof(Pose)));
    int id = Native.kerf_client_on_pose(H, tool, cb, IntPtr.Zero);
    lock (callbacks_) callbacks_[id] = cb;
    return id;
  }

  public int OnMesh(Action<Mesh> handler) {
    Native.MeshCallback cb = (beam, version, v, nv, t, nt, user) =>
        handler(CopyMesh(Marshal.PtrToStringAnsi(beam), version, v, (long)nv, t, (long)nt));
    int id = Native.kerf_client_on_mesh(H, cb, IntPtr.Zero);
    lock (callbacks_) callbacks_[id] = cb;
    return id;
  }

  public void RemoveCallback(int id) {
    Native.kerf_client_remove_callback(H, id);
    lock (callbacks_) callbacks_.Remove(id);
  }

  static Mesh CopyMesh(string beam, uint version, IntPtr v, long nv, IntPtr t, long nt) {
    var m = new Mesh { BeamId = beam, MapVersion = version, Vertices = new float[nv * 3], Triangles = new uint[nt * 3] };
    if (nv > 0) Marshal.Copy(v, m.Vertices, 0, m.Vertices.Length);
    if (nt > 0) {
      var tmp = new int[nt * 3];
      Marshal.Copy(t, tmp, 0, tmp.Length);
      Buffer.BlockCopy(tmp, 0, m.Triangles, 0, tmp.Length * 4);
    }
    return m;
  }

  // The cached mesh of a beam, or null.
  public Mesh TryGetMesh(string beam) {
    IntPtr v, t;
    UIntPtr nv, nt;
    uint version;
    if (Native.kerf_client_mesh(H, beam, out v, out nv, out t, out nt, out version) != 1) return null;
    try {
      return CopyMesh(beam, version, v, (long)nv, t, (long)nt);
    } finally {
      Native.kerf_client_free(v);
      Native.kerf_client_free(t);
    }
  }

  static void Check(string request, int code, string field, StringBuilder message) {
    if (code != 0) throw new RequestException(request, code, code == 3 ? "beam_id" : field, message.ToString());
  }

  public void Relocalize(string tool, string beam = "auto", double timeoutS = -1) {
    var msg = new StringBuilder(512);
    Check("relocalize", Native.kerf_client_relocalize(H, tool, beam, timeoutS, msg, (UIntPtr)msg.Capacity), "tool_id", msg);
  }
  public void StartMapping(string tool, string beam, double timeoutS = -1) {
    var msg = new StringBuilder(512);
    Check("start_mapping", Native.kerf_client_start_mapping(H, tool, beam, timeoutS, msg, (UIntPtr)msg.Capacity), "tool_id", msg);
  }
  public void FinishMapping(string tool, double timeoutS = -1) {
    var msg = new StringBuilder(512);
    Check("finish_mapping", Native.kerf_client_finish_mapping(H, tool, timeoutS, msg, (UIntPtr)msg.Capacity), "tool_id", msg);
  }
  // Asks for the mesh and returns it once it has arrived.
  public Mesh GetMesh(string beam, double timeoutS = -1) {
    var msg = new StringBuilder(512);
    Check("get_mesh", Native.kerf_client_get_mesh(H, beam, timeoutS, msg, (UIntPtr)msg.Capacity), "beam_id", msg);
    return TryGetMesh(beam);
  }
  public BeamInfo[] ListBeams(double timeoutS = -1) {
    var beams = new BeamInfo[256];
    UIntPtr count;
    int code = Native.kerf_client_list_beams(H, timeoutS, beams, (UIntPtr)beams.Length, out count);
    if (code != 0) throw new RequestException("list_beams", code, "request", "");
    Array.Resize(ref beams, Math.Min((int)count, beams.Length));
    return beams;
  }

  // Tools heard from so far.
  public string[] Tools() { return Ids(Native.kerf_client_tools); }

  // Beams whose mesh is in the cache (TryGetMesh returns them).
  public string[] MeshIds() { return Ids(Native.kerf_client_mesh_ids); }

  private string[] Ids(Func<IntPtr, byte[], UIntPtr, UIntPtr> query) {
    var buffer = new byte[64 * 64];
    int n = (int)query(H, buffer, (UIntPtr)64);
    var ids = new string[Math.Min(n, 64)];
    for (int i = 0; i < ids.Length; ++i) {
      int end = Array.IndexOf(buffer, (byte)0, i * 64);
      ids[i] = Encoding.UTF8.GetString(buffer, i * 64, (end < 0 ? i * 64 + 64 : end) - i * 64);
    }
    return ids;
  }

  public bool TryGetStatus(out ServerStatus status, out ToolStatus[] tools) {
    var buffer = new ToolStatus[64];
    bool ok = Native.kerf_client_status(H, out status, buffer, (UIntPtr)buffer.Length) == 1;
    Array.Resize(ref buffer, ok ? (int)Math.Min(status.NumTools, (uint)buffer.Length) : 0);
    tools = buffer;
    return ok;
  }

  public void Dispose() {
    if (handle_ != IntPtr.Zero) {
      Native.kerf_client_destroy(handle_);
      handle_ = IntPtr.Zero;
    }
    lock (callbacks_) callbacks_.Clear();
  }
}

}  // namespace Kerf
