// Checks that lcm-spy's own type database (lcm.spy.LCMTypeDatabase, LCM 1.3.1) finds every attsim
// message type with the fingerprint the C++ code computes.
//
//   java -cp lcm.jar:jchart2d.jar:<this class> TypeDbCheck FINGERPRINTS TYPE...
//     FINGERPRINTS  lines "attsim.<type> <16 hex digits>" written by lcmtypes_interop (C++ getHash())
//     TYPE...       the type names of lcmtypes/*.lcm (from CMake's glob)
//
// LCMTypeDatabase scans, through lcm.util.ClassDiscoverer, every *.jar named in $CLASSPATH and in
// java.class.path for classes with a static LCM_FINGERPRINT and keys them by that fingerprint;
// lcm-spy then looks up each received message by its first 8 bytes. So the check is: for each
// C++ fingerprint the database returns the class of the same name. The test runs twice, with the
// types jar in $CLASSPATH (the lcm-spy launch recipe in REFERENCES.md) and in -cp.
import java.io.BufferedReader;
import java.io.FileReader;
import java.io.IOException;
import java.lang.reflect.Field;
import java.util.Map;
import java.util.TreeMap;
import java.util.TreeSet;

import lcm.spy.LCMTypeDatabase;
import lcm.util.ClassDiscoverer;

public final class TypeDbCheck {
    private TypeDbCheck() {}

    public static void main(String[] args) throws IOException {
        if (args.length < 2) {
            System.err.println("usage: TypeDbCheck FINGERPRINTS TYPE...");
            System.exit(2);
        }
        Map<String, Long> cppFingerprints = new TreeMap<>();
        try (BufferedReader in = new BufferedReader(new FileReader(args[0]))) {
            for (String line; (line = in.readLine()) != null; ) {
                if (line.isBlank()) continue;
                String[] parts = line.trim().split("\\s+");
                cppFingerprints.put(parts[0], Long.parseUnsignedLong(parts[1], 16));
            }
        }
        TreeSet<String> lcmFileTypes = new TreeSet<>();
        for (int i = 1; i < args.length; i++) lcmFileTypes.add("attsim." + args[i]);

        int failures = 0;
        if (!cppFingerprints.keySet().equals(lcmFileTypes)) {
            System.err.println("FAIL: C++ types " + cppFingerprints.keySet()
                               + " differ from the .lcm files " + lcmFileTypes);
            failures++;
        }

        // What lcm-spy does at start-up ("Found N LCM types").
        LCMTypeDatabase database = new LCMTypeDatabase();
        for (Map.Entry<String, Long> entry : cppFingerprints.entrySet()) {
            String name = entry.getKey();
            long fingerprint = entry.getValue();
            Class<?> cls = database.getClassByFingerprint(fingerprint);
            if (cls == null) {
                System.err.printf("FAIL: %s: no class with fingerprint %016x in lcm-spy's database%n",
                                  name, fingerprint);
                failures++;
            } else if (!cls.getName().equals(name)) {
                System.err.printf("FAIL: fingerprint %016x of %s maps to %s%n", fingerprint, name,
                                  cls.getName());
                failures++;
            } else {
                System.out.printf("ok   %-30s %016x%n", name, fingerprint);
            }
        }

        // Every attsim class lcm-spy can see must come from a current .lcm file (a stale jar
        // would show types that no process speaks any more).
        TreeMap<String, Long> seen = new TreeMap<>();
        ClassDiscoverer.findClasses(new ClassDiscoverer.ClassVisitor() {
            @Override
            @SuppressWarnings("rawtypes")
            public void classFound(String jar, Class cls) {
                if (!cls.getName().startsWith("attsim.")) return;
                try {
                    Field field = cls.getField("LCM_FINGERPRINT");
                    seen.put(cls.getName(), field.getLong(null));
                } catch (NoSuchFieldException | IllegalAccessException ex) {
                    // not an LCM type
                }
            }
        });
        if (!seen.keySet().equals(lcmFileTypes)) {
            System.err.println("FAIL: lcm-spy sees attsim types " + seen.keySet()
                               + " but the .lcm files are " + lcmFileTypes);
            failures++;
        }
        for (Map.Entry<String, Long> entry : seen.entrySet()) {
            Long cpp = cppFingerprints.get(entry.getKey());
            if (cpp != null && cpp.longValue() != entry.getValue().longValue()) {
                System.err.printf("FAIL: %s: Java LCM_FINGERPRINT %016x != C++ getHash() %016x%n",
                                  entry.getKey(), entry.getValue(), cpp);
                failures++;
            }
        }

        System.out.printf("TypeDbCheck: %d attsim types expected, %d seen by lcm-spy, %d failures%n",
                          lcmFileTypes.size(), seen.size(), failures);
        System.exit(failures == 0 ? 0 : 1);
    }
}
