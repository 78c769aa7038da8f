// A System.IO.Ports client of `al5d-fw serve`, as a .NET GUI would open the board's port,
// compiled and run by tests/link/test_mono_serialport.py under Mono:
//
//   mcs -out:Al5dSerialClient.exe -r:System.dll Al5dSerialClient.cs
//   mono Al5dSerialClient.exe open PORT
//   mono Al5dSerialClient.exe exchange PORT REQUESTS_FILE [QUIET_MS [DEADLINE_MS]]
//   mono Al5dSerialClient.exe list
//   mono Al5dSerialClient.exe datareceived PORT REQUEST_HEX [WAIT_MS]
//
// Every mode opens the port as a GUI does: 57600 baud 8N1, no handshake, DtrEnable and
// RtsEnable true. Output, one item per line:
//   open          "open OK" (exit 0), or "error TYPE: MESSAGE" (exit 1)
//   exchange      "open OK stale=N" (N bytes waiting at the open, discarded), then for each
//                 request line (a frame in hex) "reply HEX": what came after writing it,
//                 read by polling BytesToRead/Read (never DataReceived) until the line has
//                 been quiet for QUIET_MS after a packet's END, or DEADLINE_MS passed
//   list          "port NAME" for each of SerialPort.GetPortNames()
//   datareceived  "events N waiting M": N DataReceived events raised, M bytes in
//                 BytesToRead, WAIT_MS after writing REQUEST_HEX
// Any exception: "error TYPE: MESSAGE", exit 1. Bad arguments: usage on stderr, exit 2.

using System;
using System.Collections.Generic;
using System.Diagnostics;
using System.IO;
using System.IO.Ports;
using System.Text;
using System.Threading;

public static class Al5dSerialClient
{
    const int Baud = 57600;
    const byte End = 0xC0;

    static SerialPort Open(string name)
    {
        var port = new SerialPort(name, Baud, Parity.None, 8, StopBits.One);
        port.Handshake = Handshake.None;
        port.DtrEnable = true;
        port.RtsEnable = true;
        port.ReadTimeout = 1000;
        port.WriteTimeout = 2000;
        port.Open();
        return port;
    }

    static string Hex(List<byte> data)
    {
        var text = new StringBuilder(data.Count * 2);
        foreach (byte b in data)
            text.Append(b.ToString("x2"));
        return text.ToString();
    }

    static byte[] Unhex(string hex)
    {
        hex = hex.Trim();
        if (hex.Length % 2 != 0)
            throw new FormatException("odd number of hex digits: " + hex);
        var data = new byte[hex.Length / 2];
        for (int i = 0; i < data.Length; i++)
            data[i] = Convert.ToByte(hex.Substring(2 * i, 2), 16);
        return data;
    }

    // What arrives after a request: polled until quiet for quietMs after an END, or deadline.
    static List<byte> Collect(SerialPort port, int quietMs, int deadlineMs)
    {
        var got = new List<byte>();
        var buffer = new byte[4096];
        var clock = Stopwatch.StartNew();
        long last = 0;
        while (clock.ElapsedMilliseconds < deadlineMs)
        {
            int waiting = port.BytesToRead;
            if (waiting > 0)
            {
                int count = port.Read(buffer, 0, Math.Min(waiting, buffer.Length));
                for (int i = 0; i < count; i++)
                    got.Add(buffer[i]);
                last = clock.ElapsedMilliseconds;
                continue;
            }
            bool atBoundary = got.Count > 0 && got[got.Count - 1] == End;
            if (atBoundary && clock.ElapsedMilliseconds - last >= quietMs)
                break;
            Thread.Sleep(5);
        }
        return got;
    }

    static int OpenOnly(string name)
    {
        using (var port = Open(name))
            Console.WriteLine("open OK");
        return 0;
    }

    static int Exchange(string name, string requestsFile, int quietMs, int deadlineMs)
    {
        var requests = new List<byte[]>();
        foreach (string line in File.ReadAllLines(requestsFile))
            if (line.Trim().Length > 0)
                requests.Add(Unhex(line));
        using (var port = Open(name))
        {
            int stale = port.BytesToRead;
            port.DiscardInBuffer();
            Console.WriteLine("open OK stale=" + stale);
            foreach (byte[] request in requests)
            {
                port.Write(request, 0, request.Length);
                Console.WriteLine("reply " + Hex(Collect(port, quietMs, deadlineMs)));
            }
        }
        return 0;
    }

    static int List()
    {
        foreach (string name in SerialPort.GetPortNames())
            Console.WriteLine("port " + name);
        return 0;
    }

    static int DataReceived(string name, string requestHex, int waitMs)
    {
        int events = 0;
        using (var port = Open(name))
        {
            port.DiscardInBuffer();
            port.DataReceived += (sender, e) => Interlocked.Increment(ref events);
            byte[] request = Unhex(requestHex);
            port.Write(request, 0, request.Length);
            Thread.Sleep(waitMs);
            Console.WriteLine("events " + Thread.VolatileRead(ref events) + " waiting " + port.BytesToRead);
        }
        return 0;
    }

    static int Usage()
    {
        Console.Error.WriteLine(
            "usage: Al5dSerialClient.exe open PORT | exchange PORT REQUESTS_FILE [QUIET_MS [DEADLINE_MS]]"
            + " | list | datareceived PORT REQUEST_HEX [WAIT_MS]");
        return 2;
    }

    static int Arg(string[] args, int index, int fallback)
    {
        return args.Length > index ? int.Parse(args[index]) : fallback;
    }

    public static int Main(string[] args)
    {
        string mode = args.Length > 0 ? args[0] : "";
        try
        {
            if (mode == "open" && args.Length == 2)
                return OpenOnly(args[1]);
            if (mode == "exchange" && args.Length >= 3 && args.Length <= 5)
                return Exchange(args[1], args[2], Arg(args, 3, 200), Arg(args, 4, 10000));
            if (mode == "list" && args.Length == 1)
                return List();
            if (mode == "datareceived" && args.Length >= 3 && args.Length <= 4)
                return DataReceived(args[1], args[2], Arg(args, 3, 1000));
        }
        catch (Exception e)
        {
            Console.WriteLine("error " + e.GetType().FullName + ": " + e.Message);
            return 1;
        }
        return Usage();
    }
}
