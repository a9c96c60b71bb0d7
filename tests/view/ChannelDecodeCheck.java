// Decodes live LCM traffic the way lcm-spy does: lcm.spy.LCMTypeDatabase (LCM 1.3.1) finds the
// class of each message by its 8-byte fingerprint among the jars of $CLASSPATH / java.class.path,
// and the generated class's byte[] constructor decodes it.
//
//   java -cp lcm.jar:jchart2d.jar:<this class> ChannelDecodeCheck URL TIMEOUT_S CHANNEL...
//
// Passes when every named CHANNEL has had at least one message decoded and no message on any
// channel failed (unknown fingerprint or decode error) before TIMEOUT_S of wall time ran out.
import java.io.IOException;
import java.util.Map;
import java.util.TreeMap;
import java.util.TreeSet;

import lcm.lcm.LCM;
import lcm.lcm.LCMDataInputStream;
import lcm.lcm.LCMSubscriber;
import lcm.spy.LCMTypeDatabase;

public final class ChannelDecodeCheck implements LCMSubscriber {
    private final LCMTypeDatabase database = new LCMTypeDatabase();
    private final Map<String, Integer> decoded = new TreeMap<>();
    private final Map<String, String> types = new TreeMap<>();
    private final Map<String, String> failures = new TreeMap<>();

    private ChannelDecodeCheck() {}

    @Override
    public synchronized void messageReceived(LCM lcm, String channel, LCMDataInputStream ins) {
        // LCM's own start-up self test (every new LCM instance), not an attsim channel.
        if (channel.equals("LCM_SELF_TEST")) return;
        try {
            byte[] data = new byte[ins.available()];
            ins.readFully(data);
            if (data.length < 8) {
                failures.put(channel, "message shorter than a fingerprint");
                return;
            }
            long fingerprint = 0;
            for (int i = 0; i < 8; i++) fingerprint = (fingerprint << 8) | (data[i] & 0xffL);
            Class<?> cls = database.getClassByFingerprint(fingerprint);
            if (cls == null) {
                failures.put(channel, String.format("no type with fingerprint %016x", fingerprint));
                return;
            }
            cls.getConstructor(byte[].class).newInstance((Object) data);
            decoded.merge(channel, 1, Integer::sum);
            types.put(channel, cls.getName());
        } catch (IOException | ReflectiveOperationException ex) {
            failures.put(channel, ex.toString());
        }
    }

    private synchronized boolean allDecoded(TreeSet<String> wanted) {
        return decoded.keySet().containsAll(wanted);
    }

    public static void main(String[] args) throws IOException, InterruptedException {
        if (args.length < 3) {
            System.err.println("usage: ChannelDecodeCheck URL TIMEOUT_S CHANNEL...");
            System.exit(2);
        }
        LCM lcm = args[0].isEmpty() ? new LCM() : new LCM(args[0]);
        double timeoutS = Double.parseDouble(args[1]);
        TreeSet<String> wanted = new TreeSet<>();
        for (int i = 2; i < args.length; i++) wanted.add(args[i]);

        ChannelDecodeCheck check = new ChannelDecodeCheck();
        lcm.subscribe(".*", check);
        long deadline = System.nanoTime() + (long) (timeoutS * 1e9);
        while (System.nanoTime() < deadline && !check.allDecoded(wanted)) Thread.sleep(100);
        lcm.close();

        synchronized (check) {
            for (Map.Entry<String, Integer> e : check.decoded.entrySet()) {
                System.out.printf("decoded %-16s %-28s %d msgs%n", e.getKey(),
                                  check.types.get(e.getKey()), e.getValue());
            }
            int bad = 0;
            for (Map.Entry<String, String> e : check.failures.entrySet()) {
                System.err.println("FAIL: " + e.getKey() + ": " + e.getValue());
                bad++;
            }
            for (String w : wanted) {
                if (!check.decoded.containsKey(w)) {
                    System.err.println("FAIL: nothing decoded on " + w + " within " + timeoutS + " s");
                    bad++;
                }
            }
            System.out.println(bad == 0 ? "ChannelDecodeCheck: ok" : "ChannelDecodeCheck: FAILED");
            System.exit(bad == 0 ? 0 : 1);
        }
    }
}
