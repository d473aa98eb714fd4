<root BTCPP_format="4">
    <BehaviorTree ID="MainTree">
        <Sequence>
            <AlwaysSuccess/>
            <ThrowRuntimeError/>
        </Sequence>
    </BehaviorTree>
</root>
