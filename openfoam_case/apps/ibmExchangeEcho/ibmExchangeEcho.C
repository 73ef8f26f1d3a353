/*---------------------------------------------------------------------------*\
  erosim: ibmExchangeEcho

Description
    The fluid's end of the exchange protocol without the fluid: connects like the
    immersedBoundaryForce option (HELLO), then answers every MARKERS frame with a
    FORCES frame of the same size, until STOP. Used by benchmarks/bench_ibm.py to
    time the exchange round trip of the project's two real implementations
    (couplerChannel.C here, coupler/transport.py there) without a flow solve.

Usage
    ibmExchangeEcho <socket path> | -file <directory>
\*---------------------------------------------------------------------------*/

#include "couplerChannel.H"
#include "dictionary.H"
#include "IOstreams.H"

using namespace Foam;

int main(int argc, char* argv[])
{
    if (argc < 2)
    {
        Info<< "usage: ibmExchangeEcho <socket path> | -file <directory>" << endl;
        return 1;
    }
    dictionary dict;
    if (std::string(argv[1]) == "-file" && argc > 2)
    {
        dict.add("transport", word("file"));
        dict.add("directory", fileName(argv[2]));
    }
    else
    {
        dict.add("transport", word("socket"));
        dict.add("address", fileName(argv[1]));
    }
    dict.add("timeout", 60.0);
    autoPtr<ibm::couplerChannel> channel(ibm::couplerChannel::New(dict));

    ibm::payloadWriter hello;
    hello.put(int32_t(1));
    hello.put(int32_t(1));
    hello.put(0.0);
    hello.putText("ibmExchangeEcho");
    channel->send(ibm::HELLO, hello.bytes());
    std::vector<char> payload;
    channel->receive(payload);

    label windows = 0;
    while (true)
    {
        const uint32_t kind = channel->receive(payload);
        if (kind == ibm::STOP)
        {
            break;
        }
        ibm::payloadReader in(payload, "MARKERS");
        const label n = in.getInt();
        const label steps = in.getInt();
        const double t = in.getDouble();
        vectorField X(n), U(n);
        scalarField V(n);
        labelList active(n);
        in.get(X);
        in.get(U);
        in.get(V);
        in.get(active);
        in.checkEnd();

        ibm::payloadWriter out;
        out.put(int32_t(n));
        out.put(int32_t(steps));
        out.put(int32_t(0));
        out.put(int32_t(0));
        out.put(t);
        out.put(0.0);
        out.put(vector(sum(U)));
        out.put(0.0);
        out.put(U);  // echo the velocities as forces
        channel->send(ibm::FORCES, out.bytes());
        ++windows;
    }
    channel->send(ibm::BYE, std::vector<char>());
    Info<< "ibmExchangeEcho: " << windows << " windows" << endl;
    return 0;
}
