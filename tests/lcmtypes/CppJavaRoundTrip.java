// Java side of the C++ <-> Java round trip (LCM 1.3.1 generated Java, as lcm-spy decodes).
//
//   java -cp lcm.jar:attsim_types.jar:<this class> CppJavaRoundTrip DIR
//
// For each sample written by `lcmtypes_interop write DIR`: decodes DIR/<sample>.bin, writes every
// field in the dump format of tests/lcmtypes/field_dump.hpp (doubles as raw IEEE-754 bits, strings
// as their bytes, both in hex) and compares it line by line with DIR/<sample>.txt from C++;
// re-encodes and requires the same bytes; writes them to DIR/<sample>_java.bin for
// `lcmtypes_interop verify DIR`. The dump is written by hand here, field by field, so it is an
// independent check of the C++ field visitor as well.
import java.io.ByteArrayOutputStream;
import java.io.DataOutputStream;
import java.io.IOException;
import java.nio.file.Files;
import java.nio.file.Path;
import java.nio.file.Paths;
import java.util.ArrayList;
import java.util.Arrays;
import java.util.List;

import attsim.attitude_truth_t;
import attsim.header_t;
import attsim.heartbeat_t;
import lcm.lcm.LCMEncodable;

public final class CppJavaRoundTrip {
    private CppJavaRoundTrip() {}

    private static final class Dump {
        final List<String> lines = new ArrayList<>();

        void put(String path, long value) { lines.add(path + "=" + value); }

        void put(String path, double value) {
            lines.add(path + "=" + String.format("%016x", Double.doubleToRawLongBits(value)));
        }

        void put(String path, double[] values) {
            for (int i = 0; i < values.length; i++) put(path + "[" + i + "]", values[i]);
        }

        // LCM 1.3.1 Java decodes each string byte to one char (Latin-1), so the low byte of each
        // char is the byte on the wire.
        void put(String path, String value) {
            StringBuilder hex = new StringBuilder();
            for (int i = 0; i < value.length(); i++) hex.append(String.format("%02x", value.charAt(i) & 0xff));
            lines.add(path + "=" + hex);
        }

        void header(header_t h) {
            put("header.utime", h.utime);
            put("header.sim_utime", h.sim_utime);
            put("header.seq", h.seq);
            put("header.publisher_id", h.publisher_id);
        }
    }

    static List<String> dump(attitude_truth_t m) {
        Dump d = new Dump();
        d.header(m.header);
        d.put("q_ib", m.q_ib);
        d.put("omega_b", m.omega_b);
        d.put("alpha_b", m.alpha_b);
        d.put("torque_control_b", m.torque_control_b);
        d.put("torque_disturbance_b", m.torque_disturbance_b);
        d.put("num_wheels", m.num_wheels);
        d.put("wheel_speed", m.wheel_speed);
        d.put("wheel_torque", m.wheel_torque);
        d.put("h_total_i", m.h_total_i);
        d.put("kinetic_energy", m.kinetic_energy);
        d.put("theta_b", m.theta_b);
        d.put("position_i", m.position_i);
        return d.lines;
    }

    static List<String> dump(heartbeat_t m) {
        Dump d = new Dump();
        d.header(m.header);
        d.put("process", m.process);
        d.put("pid", m.pid);
        d.put("start_utime", m.start_utime);
        d.put("sim_utime", m.sim_utime);
        d.put("rate_hz", m.rate_hz);
        d.put("configured_rate_hz", m.configured_rate_hz);
        d.put("jitter_p99_us", m.jitter_p99_us);
        d.put("jitter_max_us", m.jitter_max_us);
        d.put("msgs_in", m.msgs_in);
        d.put("msgs_out", m.msgs_out);
        d.put("decode_errors", m.decode_errors);
        d.put("rejected", m.rejected);
        d.put("seq_gaps", m.seq_gaps);
        d.put("state", m.state);
        d.put("note", m.note);
        return d.lines;
    }

    static byte[] encode(LCMEncodable m) throws IOException {
        ByteArrayOutputStream bytes = new ByteArrayOutputStream();
        m.encode(new DataOutputStream(bytes));
        return bytes.toByteArray();
    }

    static int check(Path dir, String sample, List<String> javaDump, byte[] cppBytes, byte[] javaBytes)
            throws IOException {
        int failures = 0;
        List<String> cppDump = Files.readAllLines(dir.resolve(sample + ".txt"));
        if (!javaDump.equals(cppDump)) {
            failures++;
            for (int i = 0; i < Math.max(javaDump.size(), cppDump.size()); i++) {
                String j = i < javaDump.size() ? javaDump.get(i) : "<none>";
                String c = i < cppDump.size() ? cppDump.get(i) : "<none>";
                if (!j.equals(c)) {
                    System.err.println("FAIL: " + sample + ": Java " + j + " != C++ " + c);
                    break;
                }
            }
        }
        if (!Arrays.equals(javaBytes, cppBytes)) {
            failures++;
            System.err.println("FAIL: " + sample + ": Java re-encoding (" + javaBytes.length
                               + " bytes) differs from C++ encoding (" + cppBytes.length + " bytes)");
        }
        Files.write(dir.resolve(sample + "_java.bin"), javaBytes);
        System.out.printf("%s %s: %d fields, %d bytes%n", failures == 0 ? "ok  " : "FAIL", sample,
                          javaDump.size(), javaBytes.length);
        return failures;
    }

    public static void main(String[] args) throws IOException {
        if (args.length != 1) {
            System.err.println("usage: CppJavaRoundTrip DIR");
            System.exit(2);
        }
        Path dir = Paths.get(args[0]);
        int failures = 0;
        int wheelsSeen = 0;
        for (String sample : new String[] {"truth_3_wheels", "truth_0_wheels"}) {
            byte[] cpp = Files.readAllBytes(dir.resolve(sample + ".bin"));
            attitude_truth_t truth = new attitude_truth_t(cpp);
            if (truth.wheel_speed.length != truth.num_wheels || truth.wheel_torque.length != truth.num_wheels) {
                System.err.println("FAIL: " + sample + ": array lengths disagree with num_wheels");
                failures++;
            }
            wheelsSeen += truth.num_wheels;
            failures += check(dir, sample, dump(truth), cpp, encode(truth));
        }
        if (wheelsSeen != 3) {
            System.err.println("FAIL: expected 3 + 0 wheels in the truth samples, saw " + wheelsSeen);
            failures++;
        }
        byte[] cpp = Files.readAllBytes(dir.resolve("heartbeat_utf8.bin"));
        heartbeat_t heartbeat = new heartbeat_t(cpp);
        String note = new String(heartbeat.note.getBytes(java.nio.charset.StandardCharsets.ISO_8859_1),
                                 java.nio.charset.StandardCharsets.UTF_8);
        if (!note.contains("\u03c9") || !note.contains("\ud83d\ude80")) {  // omega and a rocket
            System.err.println("FAIL: heartbeat note bytes are not the UTF-8 text sent: " + note);
            failures++;
        }
        failures += check(dir, "heartbeat_utf8", dump(heartbeat), cpp, encode(heartbeat));

        // A buffer of another type must be refused on its fingerprint, as in C++.
        try {
            new heartbeat_t(Files.readAllBytes(dir.resolve("truth_3_wheels.bin")));
            System.err.println("FAIL: attitude_truth_t bytes decoded as heartbeat_t");
            failures++;
        } catch (IOException expected) {
            System.out.println("ok   attitude_truth_t bytes refused as heartbeat_t: " + expected.getMessage());
        }
        System.exit(failures == 0 ? 0 : 1);
    }
}
