// A Unity/HoloLens-shaped Kerf client: wait for kerfd, relocalize a tool,
// receive poses (callback on the DDS thread -> queue -> "main loop", as a
// MonoBehaviour's Update() would drain it) and one beam mesh.
//   mono KerfExample.exe [--domain N] [--tool drill] [--beam beam-7] [--seconds 2]
// Exit 0 when poses and the mesh arrived; prints one line per item.
using System;
using System.Collections.Concurrent;
using System.Threading;

class KerfExample {
  static int Main(string[] args) {
    int domain = -1;
    string tool = "drill", beam = "auto", meshBeam = "";
    double seconds = 2.0;
    for (int i = 0; i + 1 < args.Length; i += 2) {
      switch (args[i]) {
        case "--domain": domain = int.Parse(args[i + 1]); break;
        case "--tool": tool = args[i + 1]; break;
        case "--beam": beam = args[i + 1]; break;
        case "--mesh": meshBeam = args[i + 1]; break;
        case "--seconds": seconds = double.Parse(args[i + 1], System.Globalization.CultureInfo.InvariantCulture); break;
        default: Console.Error.WriteLine("unknown option " + args[i]); return 2;
      }
    }
    Console.WriteLine("kerf C# client " + Kerf.Client.Version + ", protocol " + Kerf.Client.ProtocolVersion);
    using (var client = new Kerf.Client(domain)) {
      if (!client.WaitForServer(20.0)) { Console.Error.WriteLine("no kerfd on domain " + domain); return 1; }
      try {
        client.Relocalize(tool, beam, 10.0);
      } catch (Kerf.RequestException e) {
        Console.Error.WriteLine(e.Message);
        return 1;
      }
      var queue = new ConcurrentQueue<Kerf.Pose>();
      int id = client.OnPose(tool, p => queue.Enqueue(p));  // DDS thread: copy and return
      int received = 0;
      var end = DateTime.UtcNow.AddSeconds(seconds);
      while (DateTime.UtcNow < end) {  // the "Update()" loop
        Kerf.Pose p;
        while (queue.TryDequeue(out p)) {
          ++received;
          if (received <= 3 || received % 30 == 0)
            Console.WriteLine(string.Format(System.Globalization.CultureInfo.InvariantCulture,
                "pose {0} {1} seq {2} state {3} p ({4:F4}, {5:F4}, {6:F4}) q ({7:F4}, {8:F4}, {9:F4}, {10:F4}) sigma_x {11:F4} m",
                p.ToolId, p.BeamId, p.FrameSeq, p.State, p.Position[0], p.Position[1], p.Position[2],
                p.Orientation[0], p.Orientation[1], p.Orientation[2], p.Orientation[3], Math.Sqrt(p.Covariance[0])));
        }
        Thread.Sleep(16);
      }
      client.RemoveCallback(id);
      Kerf.Pose ahead;
      if (client.TryPredict(tool, Kerf.Client.Now() + 0.016, out ahead))
        Console.WriteLine(string.Format(System.Globalization.CultureInfo.InvariantCulture,
            "predicted +16 ms: ({0:F4}, {1:F4}, {2:F4})", ahead.Position[0], ahead.Position[1], ahead.Position[2]));
      string meshId = meshBeam != "" ? meshBeam : beam;
      Kerf.Mesh mesh = null;
      try {
        mesh = client.GetMesh(meshId, 10.0);
      } catch (Kerf.RequestException e) {
        Console.Error.WriteLine(e.Message);
      }
      if (mesh != null)
        Console.WriteLine("mesh " + mesh.BeamId + " v" + mesh.MapVersion + ": " + mesh.VertexCount +
                          " vertices, " + mesh.TriangleCount + " triangles, first vertex (" +
                          mesh.Vertices[0].ToString(System.Globalization.CultureInfo.InvariantCulture) + ", " +
                          mesh.Vertices[1].ToString(System.Globalization.CultureInfo.InvariantCulture) + ", " +
                          mesh.Vertices[2].ToString(System.Globalization.CultureInfo.InvariantCulture) + ")");
      Console.WriteLine("cached meshes: " + string.Join(" ", client.MeshIds()));
      Kerf.ServerStatus status;
      Kerf.ToolStatus[] tools;
      if (client.TryGetStatus(out status, out tools))
        Console.WriteLine("server " + status.ServerId + " " + status.Version + ", " + tools.Length + " tools");
      try {
        client.Relocalize("no-such-tool", "auto", 5.0);
      } catch (Kerf.RequestException e) {
        Console.WriteLine("refused as expected: " + e.Message);
      }
      Console.WriteLine("received " + received + " poses");
      return received > 0 && mesh != null && mesh.VertexCount > 0 ? 0 : 1;
    }
  }
}
