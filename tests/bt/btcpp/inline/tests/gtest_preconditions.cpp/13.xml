    <root BTCPP_format="4" >
        <BehaviorTree ID="MainTree">
            <Sequence>
                <AlwaysSuccess _skipIf="skip"/>
            </Sequence>
        </BehaviorTree>
    </root>
